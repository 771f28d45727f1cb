//! 16-bit depth PNGs, 8-bit colour and label PNGs.

use std::io::Cursor;
use std::path::Path;

use crate::error::{Result, RgbdError};
use crate::image::{DepthImage, RgbImage};

/// How depth is stored in a 16-bit PNG.
///
/// ```
/// use rgbd_fusion::io::DepthEncoding;
/// let e = DepthEncoding::Apc2016BitRotated;
/// assert_eq!(e.decode(e.encode(0.8123).unwrap()), 0.8123);
/// assert_eq!(DepthEncoding::MILLIMETRES.decode(1500), 1.5);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DepthEncoding {
    /// `metres = value * metres_per_unit`; value 0 = missing.
    Scaled {
        /// Size of one unit in metres (0.001 for millimetres).
        metres_per_unit: f64,
    },
    /// The APC 2016 vision toolbox (Princeton/MIT) encoding: the stored
    /// value is the depth in 1/10000 m, bit-rotated left by 3, i.e.
    /// `metres = (((v << 13) | (v >> 3)) & 0xFFFF) / 10000`.
    Apc2016BitRotated,
}

impl DepthEncoding {
    /// Millimetres (Kinect, RealSense raw, most ROS drivers).
    pub const MILLIMETRES: DepthEncoding = DepthEncoding::Scaled { metres_per_unit: 1e-3 };
    /// 1/10000 m (NYU Depth v2 as distributed with HHA code, toolbox unrotated).
    pub const TENTH_MILLIMETRES: DepthEncoding = DepthEncoding::Scaled { metres_per_unit: 1e-4 };
    /// TUM RGB-D benchmark: 1/5000 m.
    pub const TUM: DepthEncoding = DepthEncoding::Scaled { metres_per_unit: 2e-4 };

    fn check(&self) -> Result<()> {
        match *self {
            DepthEncoding::Scaled { metres_per_unit } if !(metres_per_unit.is_finite() && metres_per_unit > 0.0) => {
                Err(RgbdError::InvalidArgument(format!(
                    "metres_per_unit must be finite and positive, got {metres_per_unit}"
                )))
            }
            _ => Ok(()),
        }
    }

    fn unit_m(&self) -> f64 {
        match *self {
            DepthEncoding::Scaled { metres_per_unit } => metres_per_unit,
            DepthEncoding::Apc2016BitRotated => 1e-4,
        }
    }

    /// Depth in metres of a stored 16-bit value (0.0 = missing).
    pub fn decode(&self, v: u16) -> f32 {
        let units = match self {
            DepthEncoding::Scaled { .. } => v,
            DepthEncoding::Apc2016BitRotated => v.rotate_right(3),
        };
        (units as f64 * self.unit_m()) as f32
    }

    /// The stored 16-bit value for a depth in metres (rounded to the nearest
    /// unit; 0 for missing depth), or `None` when it does not fit in 16 bits.
    pub fn encode(&self, depth_m: f32) -> Option<u16> {
        if !(depth_m.is_finite() && depth_m >= 0.0) {
            return None;
        }
        let units = (depth_m as f64 / self.unit_m()).round();
        if units > u16::MAX as f64 {
            return None;
        }
        let units = units as u16;
        Some(match self {
            DepthEncoding::Scaled { .. } => units,
            DepthEncoding::Apc2016BitRotated => units.rotate_left(3),
        })
    }

    fn describe(&self) -> String {
        match self {
            DepthEncoding::Scaled { metres_per_unit } => format!("16-bit PNG at {metres_per_unit} m per unit"),
            DepthEncoding::Apc2016BitRotated => "APC 2016 bit-rotated 16-bit PNG (0.1 mm units)".into(),
        }
    }
}

/// An 8-bit single-channel image (labels, masks, stereo input).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GrayImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major values.
    pub data: Vec<u8>,
}

impl GrayImage {
    /// ITU-R BT.601 luma of a colour image.
    pub fn from_rgb(rgb: &RgbImage) -> Self {
        let data =
            rgb.as_raw().chunks_exact(3).map(|p| crate::image::luma_bt601([p[0], p[1], p[2]]).round() as u8).collect();
        GrayImage { width: rgb.width(), height: rgb.height(), data }
    }
}

struct Decoded {
    width: u32,
    height: u32,
    color: png::ColorType,
    depth: png::BitDepth,
    data: Vec<u8>,
}

fn read_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| RgbdError::io(path, e))
}

/// Largest decoded PNG accepted, bytes (a 7680 × 4320 RGB frame is 100 MB).
pub const MAX_DECODED_PNG_BYTES: usize = 1 << 30;

/// Deflate expands data at most about 1032-fold: a header that promises more
/// pixels than its file can hold is refused before anything is allocated.
const MAX_DEFLATE_RATIO: usize = 1100;

fn decode(bytes: &[u8], name: &str, expand: bool) -> Result<Decoded> {
    let err = |e: png::DecodingError| RgbdError::PngDecode { name: name.to_owned(), source: Box::new(e) };
    let mut decoder = png::Decoder::new(Cursor::new(bytes));
    decoder.set_transformations(if expand { png::Transformations::EXPAND } else { png::Transformations::IDENTITY });
    let mut reader = decoder.read_info().map_err(err)?;
    let too_large = |what: String| RgbdError::PngDecode { name: name.to_owned(), source: what.into() };
    let (w, h) = (reader.info().width, reader.info().height);
    let size = reader.output_buffer_size().ok_or_else(|| too_large(format!("a {w} × {h} image is too large")))?;
    if size > MAX_DECODED_PNG_BYTES {
        return Err(too_large(format!(
            "header declares {w} × {h} ({size} bytes decoded), over the {MAX_DECODED_PNG_BYTES}-byte limit"
        )));
    }
    if size > bytes.len().saturating_mul(MAX_DEFLATE_RATIO) {
        return Err(too_large(format!(
            "header declares {w} × {h} ({size} bytes decoded), more than a {}-byte file can hold",
            bytes.len()
        )));
    }
    let mut data = vec![0; size];
    let info = reader.next_frame(&mut data).map_err(err)?;
    data.truncate(info.buffer_size());
    Ok(Decoded { width: info.width, height: info.height, color: info.color_type, depth: info.bit_depth, data })
}

fn found(d: &Decoded) -> String {
    format!("{:?}-bit {:?}", d.depth, d.color).replace("Sixteen", "16").replace("Eight", "8")
}

/// Decodes a 16-bit grayscale depth PNG held in memory.
///
/// # Errors
/// [`RgbdError::PngDecode`] for a corrupt or truncated stream,
/// [`RgbdError::UnsupportedPixelFormat`] unless it is 16-bit grayscale,
/// [`RgbdError::InvalidArgument`] for a bad scale.
pub fn decode_depth_png(bytes: &[u8], encoding: DepthEncoding, name: &str) -> Result<DepthImage> {
    encoding.check()?;
    let d = decode(bytes, name, false)?;
    if d.color != png::ColorType::Grayscale || d.depth != png::BitDepth::Sixteen {
        return Err(RgbdError::UnsupportedPixelFormat {
            name: name.to_owned(),
            expected: "16-bit grayscale depth",
            found: found(&d),
        });
    }
    // Decode through a 65536-entry table: one lookup per pixel.
    let lut: Vec<f32> = (0..=u16::MAX).map(|v| encoding.decode(v)).collect();
    let data = d.data.chunks_exact(2).map(|b| lut[u16::from_be_bytes([b[0], b[1]]) as usize]).collect();
    Ok(DepthImage::from_valid_vec(d.width, d.height, data))
}

/// Reads a 16-bit grayscale depth PNG.
///
/// # Errors
/// As [`decode_depth_png`], plus [`RgbdError::Io`].
pub fn read_depth_png(path: impl AsRef<Path>, encoding: DepthEncoding) -> Result<DepthImage> {
    let path = path.as_ref();
    decode_depth_png(&read_file(path)?, encoding, &path.display().to_string())
}

fn encode_png(
    width: u32,
    height: u32,
    color: png::ColorType,
    depth: png::BitDepth,
    data: &[u8],
    name: &str,
) -> Result<Vec<u8>> {
    let err = |e: png::EncodingError| RgbdError::PngEncode { name: name.to_owned(), source: Box::new(e) };
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width, height);
        enc.set_color(color);
        enc.set_depth(depth);
        enc.set_compression(png::Compression::Fast);
        let mut w = enc.write_header().map_err(err)?;
        w.write_image_data(data).map_err(err)?;
        w.finish().map_err(err)?;
    }
    Ok(out)
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).map_err(|e| RgbdError::io(path, e))
}

/// Encodes a depth image as a 16-bit grayscale PNG.
///
/// # Errors
/// [`RgbdError::DepthOutOfRange`] for the first depth that does not fit in
/// the encoding (e.g. above 65.535 m in millimetres) — never a silent clamp.
pub fn encode_depth_png(depth: &DepthImage, encoding: DepthEncoding) -> Result<Vec<u8>> {
    encoding.check()?;
    let mut raw = Vec::with_capacity(2 * depth.as_slice().len());
    for (i, &z) in depth.as_slice().iter().enumerate() {
        let v = encoding.encode(z).ok_or_else(|| RgbdError::DepthOutOfRange {
            x: (i % depth.width() as usize) as u32,
            y: (i / depth.width() as usize) as u32,
            value_m: z,
            encoding: encoding.describe(),
        })?;
        raw.extend_from_slice(&v.to_be_bytes());
    }
    encode_png(depth.width(), depth.height(), png::ColorType::Grayscale, png::BitDepth::Sixteen, &raw, "<depth>")
}

/// Writes a depth image as a 16-bit grayscale PNG.
///
/// # Errors
/// As [`encode_depth_png`], plus [`RgbdError::Io`].
pub fn write_depth_png(path: impl AsRef<Path>, depth: &DepthImage, encoding: DepthEncoding) -> Result<()> {
    write_file(path.as_ref(), &encode_depth_png(depth, encoding)?)
}

/// Decodes an 8-bit colour PNG (RGB, RGBA, gray, gray+alpha or palette;
/// alpha is dropped, gray replicated).
///
/// # Errors
/// [`RgbdError::PngDecode`] for a corrupt stream,
/// [`RgbdError::UnsupportedPixelFormat`] for 16-bit images.
pub fn decode_rgb_png(bytes: &[u8], name: &str) -> Result<RgbImage> {
    let d = decode(bytes, name, true)?;
    if d.depth != png::BitDepth::Eight {
        return Err(RgbdError::UnsupportedPixelFormat {
            name: name.to_owned(),
            expected: "8-bit colour",
            found: found(&d),
        });
    }
    let channels = match d.color {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        png::ColorType::Indexed => unreachable!("EXPAND turns palettes into RGB"),
    };
    let data = if channels == 3 {
        d.data
    } else {
        d.data.chunks_exact(channels).flat_map(|p| if channels >= 3 { [p[0], p[1], p[2]] } else { [p[0]; 3] }).collect()
    };
    RgbImage::from_vec(d.width, d.height, data)
}

/// Reads an 8-bit colour PNG, see [`decode_rgb_png`].
///
/// # Errors
/// As [`decode_rgb_png`], plus [`RgbdError::Io`].
pub fn read_rgb_png(path: impl AsRef<Path>) -> Result<RgbImage> {
    let path = path.as_ref();
    decode_rgb_png(&read_file(path)?, &path.display().to_string())
}

/// Writes an RGB image as an 8-bit PNG.
///
/// # Errors
/// [`RgbdError::Io`] or [`RgbdError::PngEncode`].
pub fn write_rgb_png(path: impl AsRef<Path>, image: &RgbImage) -> Result<()> {
    write_file(path.as_ref(), &encode_rgb_png(image)?)
}

/// Reads an 8-bit single-channel PNG (label images, masks).
///
/// # Errors
/// [`RgbdError::Io`], [`RgbdError::PngDecode`], or
/// [`RgbdError::UnsupportedPixelFormat`] unless it is 8-bit grayscale.
pub fn read_gray8_png(path: impl AsRef<Path>) -> Result<GrayImage> {
    let path = path.as_ref();
    decode_gray8_png(&read_file(path)?, &path.display().to_string(), None)
}

/// Decodes an 8-bit single-channel PNG held in memory. With
/// `expected_size`, a stream whose header declares another size is refused
/// before any pixel buffer is allocated (for untrusted input).
///
/// # Errors
/// [`RgbdError::PngDecode`] for a corrupt stream, [`RgbdError::SizeMismatch`]
/// for another size than expected, [`RgbdError::UnsupportedPixelFormat`]
/// unless it is 8-bit grayscale.
pub fn decode_gray8_png(bytes: &[u8], name: &str, expected_size: Option<(u32, u32)>) -> Result<GrayImage> {
    if let Some((w, h)) = expected_size {
        let header = png::Decoder::new(Cursor::new(bytes))
            .read_info()
            .map_err(|e| RgbdError::PngDecode { name: name.to_owned(), source: Box::new(e) })?;
        let info = header.info();
        if (info.width, info.height) != (w, h) {
            return Err(RgbdError::SizeMismatch {
                what: name.to_owned(),
                expected_width: w,
                expected_height: h,
                found_width: info.width,
                found_height: info.height,
            });
        }
    }
    let d = decode(bytes, name, false)?;
    if d.color != png::ColorType::Grayscale || d.depth != png::BitDepth::Eight {
        return Err(RgbdError::UnsupportedPixelFormat {
            name: name.to_owned(),
            expected: "8-bit grayscale",
            found: found(&d),
        });
    }
    Ok(GrayImage { width: d.width, height: d.height, data: d.data })
}

/// Encodes an 8-bit single-channel PNG in memory.
///
/// # Errors
/// [`RgbdError::BufferLength`] if `data` does not match the size,
/// [`RgbdError::PngEncode`].
pub fn encode_gray8_png(image: &GrayImage) -> Result<Vec<u8>> {
    crate::image::check_len("gray image", image.width, image.height, image.data.len())?;
    encode_png(image.width, image.height, png::ColorType::Grayscale, png::BitDepth::Eight, &image.data, "<gray>")
}

/// Encodes 16-bit single-channel values (e.g. segment ids) as a PNG in
/// memory.
///
/// # Errors
/// [`RgbdError::BufferLength`] if `data` does not match the size,
/// [`RgbdError::PngEncode`].
pub fn encode_gray16_png(width: u32, height: u32, data: &[u16]) -> Result<Vec<u8>> {
    crate::image::check_len("16-bit image", width, height, data.len())?;
    let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_be_bytes()).collect();
    encode_png(width, height, png::ColorType::Grayscale, png::BitDepth::Sixteen, &bytes, "<gray16>")
}

/// Decodes a 16-bit single-channel PNG (e.g. segment ids) held in memory:
/// width, height and the row-major values.
///
/// # Errors
/// [`RgbdError::PngDecode`] for a corrupt stream,
/// [`RgbdError::UnsupportedPixelFormat`] unless it is 16-bit grayscale.
pub fn decode_gray16_png(bytes: &[u8], name: &str) -> Result<(u32, u32, Vec<u16>)> {
    let d = decode(bytes, name, false)?;
    if d.color != png::ColorType::Grayscale || d.depth != png::BitDepth::Sixteen {
        return Err(RgbdError::UnsupportedPixelFormat {
            name: name.to_owned(),
            expected: "16-bit grayscale",
            found: found(&d),
        });
    }
    Ok((d.width, d.height, d.data.chunks_exact(2).map(|c| u16::from_be_bytes([c[0], c[1]])).collect()))
}

/// Encodes an RGB image as a PNG in memory.
///
/// # Errors
/// [`RgbdError::PngEncode`].
pub fn encode_rgb_png(image: &RgbImage) -> Result<Vec<u8>> {
    encode_png(image.width(), image.height(), png::ColorType::Rgb, png::BitDepth::Eight, image.as_raw(), "<rgb>")
}

/// Writes an 8-bit single-channel PNG.
///
/// # Errors
/// [`RgbdError::BufferLength`] if `data` does not match the size,
/// [`RgbdError::Io`] or [`RgbdError::PngEncode`].
pub fn write_gray8_png(path: impl AsRef<Path>, image: &GrayImage) -> Result<()> {
    crate::image::check_len("gray image", image.width, image.height, image.data.len())?;
    let bytes =
        encode_png(image.width, image.height, png::ColorType::Grayscale, png::BitDepth::Eight, &image.data, "<gray>")?;
    write_file(path.as_ref(), &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A valid 1 × 1 grey PNG whose header then claims `w × h` (IHDR CRC
    /// recomputed, so only the size is wrong).
    fn png_claiming(w: u32, h: u32) -> Vec<u8> {
        let mut png = encode_gray8_png(&GrayImage { width: 1, height: 1, data: vec![0] }).unwrap();
        png[16..20].copy_from_slice(&w.to_be_bytes());
        png[20..24].copy_from_slice(&h.to_be_bytes());
        let crc = png[12..29].iter().fold(!0u32, |mut c, &b| {
            c ^= u32::from(b);
            for _ in 0..8 {
                c = if c & 1 == 1 { 0xedb8_8320 ^ (c >> 1) } else { c >> 1 };
            }
            c
        });
        png[29..33].copy_from_slice(&(!crc).to_be_bytes());
        png
    }

    #[test]
    fn a_header_promising_more_than_the_file_holds_is_refused_before_allocating() {
        // The untouched file decodes.
        assert!(decode_gray8_png(&png_claiming(1, 1), "t", None).is_ok());
        for (w, h) in [(100_000, 100_000), (3000, 3000)] {
            let png = png_claiming(w, h);
            let e = decode_gray8_png(&png, "huge.png", None).unwrap_err().to_string();
            assert!(e.contains("huge.png") && e.contains(&format!("{w} × {h}")), "{e}");
            assert!(decode_rgb_png(&png, "huge.png").is_err());
            assert!(decode_gray16_png(&png, "huge.png").is_err());
            assert!(decode_depth_png(&png, DepthEncoding::MILLIMETRES, "huge.png").is_err());
        }
    }

    fn sample() -> DepthImage {
        DepthImage::from_fn(7, 5, |x, y| if (x + y) % 3 == 0 { 0.0 } else { 0.3 + 0.1234 * x as f32 + 0.01 * y as f32 })
    }

    #[test]
    fn depth_round_trips_in_every_encoding() {
        for enc in [
            DepthEncoding::MILLIMETRES,
            DepthEncoding::TENTH_MILLIMETRES,
            DepthEncoding::TUM,
            DepthEncoding::Apc2016BitRotated,
        ] {
            let d = sample();
            let bytes = encode_depth_png(&d, enc).unwrap();
            let back = decode_depth_png(&bytes, enc, "mem").unwrap();
            assert_eq!((back.width(), back.height()), (7, 5));
            let unit = match enc {
                DepthEncoding::Scaled { metres_per_unit } => metres_per_unit as f32,
                DepthEncoding::Apc2016BitRotated => 1e-4,
            };
            for (a, b) in d.as_slice().iter().zip(back.as_slice()) {
                assert!((a - b).abs() <= 0.5 * unit + 1e-6, "{enc:?}: {a} vs {b}");
                assert_eq!(*a == 0.0, *b == 0.0);
            }
        }
    }

    #[test]
    fn apc_bit_rotation_matches_toolbox_formula() {
        for v in [0u16, 1, 7, 8, 0x1234, 0xFFFF, 0x8001] {
            let reference = ((((v as u32) << 13) | ((v as u32) >> 3)) & 0xFFFF) as f64 / 10000.0;
            assert_eq!(DepthEncoding::Apc2016BitRotated.decode(v), reference as f32);
        }
    }

    #[test]
    fn out_of_range_depth_is_an_error() {
        let mut d = DepthImage::zeros(2, 2);
        d.set(1, 1, 70.0).unwrap();
        match encode_depth_png(&d, DepthEncoding::MILLIMETRES) {
            Err(RgbdError::DepthOutOfRange { x: 1, y: 1, .. }) => {}
            other => panic!("{other:?}"),
        }
        assert!(encode_depth_png(&d, DepthEncoding::Scaled { metres_per_unit: 0.0 }).is_err());
    }

    #[test]
    fn malformed_pngs_are_typed_errors() {
        let bytes = encode_depth_png(&sample(), DepthEncoding::MILLIMETRES).unwrap();
        // Truncated at several points, including inside the header.
        for cut in [0, 5, 20, 40, bytes.len() / 2, bytes.len() - 13] {
            let r = decode_depth_png(&bytes[..cut], DepthEncoding::MILLIMETRES, "cut");
            assert!(matches!(r, Err(RgbdError::PngDecode { .. })), "cut {cut}: {r:?}");
        }
        // Corrupted payload (flip bytes in the middle of the IDAT).
        let mut bad = bytes.clone();
        let mid = bad.len() / 2;
        for b in &mut bad[mid..mid + 8] {
            *b ^= 0xA5;
        }
        assert!(decode_depth_png(&bad, DepthEncoding::MILLIMETRES, "bad").is_err());
        assert!(decode_depth_png(b"not a png at all", DepthEncoding::MILLIMETRES, "txt").is_err());
        // Wrong bit depth: an 8-bit image is not depth.
        let rgb = encode_png(2, 2, png::ColorType::Rgb, png::BitDepth::Eight, &[0; 12], "x").unwrap();
        match decode_depth_png(&rgb, DepthEncoding::MILLIMETRES, "rgb") {
            Err(RgbdError::UnsupportedPixelFormat { found, .. }) => assert!(found.contains("8-bit"), "{found}"),
            other => panic!("{other:?}"),
        }
        let gray8 = encode_png(2, 2, png::ColorType::Grayscale, png::BitDepth::Eight, &[0; 4], "x").unwrap();
        assert!(matches!(
            decode_depth_png(&gray8, DepthEncoding::MILLIMETRES, "g8"),
            Err(RgbdError::UnsupportedPixelFormat { .. })
        ));
        // And 16-bit is not colour.
        assert!(matches!(decode_rgb_png(&bytes, "d16"), Err(RgbdError::UnsupportedPixelFormat { .. })));
    }

    #[test]
    fn colour_png_conversions() {
        let rgba =
            encode_png(1, 2, png::ColorType::Rgba, png::BitDepth::Eight, &[1, 2, 3, 4, 5, 6, 7, 8], "x").unwrap();
        assert_eq!(decode_rgb_png(&rgba, "rgba").unwrap().as_raw(), &[1, 2, 3, 5, 6, 7]);
        let gray = encode_png(2, 1, png::ColorType::Grayscale, png::BitDepth::Eight, &[9, 200], "x").unwrap();
        assert_eq!(decode_rgb_png(&gray, "g").unwrap().as_raw(), &[9, 9, 9, 200, 200, 200]);
    }
}
