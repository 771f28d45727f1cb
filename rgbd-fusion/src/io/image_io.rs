//! Image files through the `image` crate: 16-bit depth PNGs, colour
//! images (PNG, JPEG, …), 8-bit label PNGs.

use std::io::Cursor;
use std::path::Path;

use image::codecs::png::PngEncoder;
use image::{DynamicImage, ImageBuffer, ImageDecoder, ImageFormat, ImageReader, Luma};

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

    pub(crate) fn check(&self) -> Result<()> {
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

    pub(crate) fn describe(&self) -> String {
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

fn read_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| RgbdError::io(path, e))
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).map_err(|e| RgbdError::io(path, e))
}

/// Largest decoded image accepted, bytes (a 7680 × 4320 RGB frame is 100 MB).
pub const MAX_DECODED_IMAGE_BYTES: u64 = 1 << 30;

/// Deflate expands data at most about 1032-fold: a PNG header that promises
/// more pixels than its file can hold is refused before anything is
/// allocated.
const MAX_DEFLATE_RATIO: u64 = 1100;

/// A JPEG codes every 8 × 8 block's DC coefficient with at least one bit,
/// in baseline and progressive files alike (arithmetic coding, which could
/// do less, is not decoded): with the largest sampling factors (4 × 4 luma
/// blocks per chroma block) that is at most 3072 decoded bytes per 18 bits,
/// about 1365 per file byte. A header promising more than this bound with
/// margin is truncated or forged (found by fuzzing: a 1.6 kB file declaring
/// 65517 × 250 pixels kept the decoder busy for seconds).
const MAX_JPEG_RATIO: u64 = 2048;

/// Other formats have no such bound (LZ77 and LZW runs, WebP colour
/// caches), but no camera image comes near 32768 decoded bytes per file
/// byte: a 100-byte file cannot make the decoder allocate more than 3.2 MB.
const MAX_OTHER_RATIO: u64 = 1 << 15;

fn decode_error(name: &str, e: impl std::error::Error + Send + Sync + 'static) -> RgbdError {
    RgbdError::ImageDecode { name: name.to_owned(), source: Box::new(e) }
}

fn too_large(name: &str, what: String) -> RgbdError {
    RgbdError::ImageDecode { name: name.to_owned(), source: what.into() }
}

/// Decodes any format the `image` crate was built with (PNG and, with the
/// default `jpeg` feature, JPEG; the others when a crate in the build enables
/// them on `image`), after refusing a header that declares more than
/// [`MAX_DECODED_IMAGE_BYTES`] or more than the file can hold, or (with
/// `expected_size`) another size, all from the one header parse.
fn decode(bytes: &[u8], name: &str, expected_size: Option<(u32, u32)>) -> Result<DynamicImage> {
    let mut reader = ImageReader::new(Cursor::new(bytes)).with_guessed_format().map_err(|e| decode_error(name, e))?;
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(MAX_DECODED_IMAGE_BYTES);
    reader.limits(limits);
    let ratio = match reader.format() {
        Some(ImageFormat::Png) => MAX_DEFLATE_RATIO,
        Some(ImageFormat::Jpeg) => MAX_JPEG_RATIO,
        _ => MAX_OTHER_RATIO,
    };
    let decoder = reader.into_decoder().map_err(|e| decode_error(name, e))?;
    let (w, h) = decoder.dimensions();
    if let Some((ew, eh)) = expected_size.filter(|&e| e != (w, h)) {
        return Err(RgbdError::SizeMismatch {
            what: name.to_owned(),
            expected_width: ew,
            expected_height: eh,
            found_width: w,
            found_height: h,
        });
    }
    let size = decoder.total_bytes();
    if size > MAX_DECODED_IMAGE_BYTES {
        return Err(too_large(
            name,
            format!("header declares {w} × {h} ({size} bytes decoded), over the {MAX_DECODED_IMAGE_BYTES}-byte limit"),
        ));
    }
    if size > (bytes.len() as u64).saturating_mul(ratio) {
        return Err(too_large(
            name,
            format!("header declares {w} × {h} ({size} bytes decoded), more than a {}-byte file can hold", bytes.len()),
        ));
    }
    DynamicImage::from_decoder(decoder).map_err(|e| decode_error(name, e))
}

fn found(image: &DynamicImage) -> String {
    format!("{:?}", image.color())
}

fn unsupported(name: &str, expected: &'static str, image: &DynamicImage) -> RgbdError {
    RgbdError::UnsupportedPixelFormat { name: name.to_owned(), expected, found: found(image) }
}

fn encode_png<P>(image: &ImageBuffer<P, Vec<P::Subpixel>>, name: &str) -> Result<Vec<u8>>
where
    P: image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
{
    use image::EncodableLayout;
    encode_png_bytes(image.as_raw().as_bytes(), image.width(), image.height(), P::COLOR_TYPE, name)
}

/// PNG of 8-bit samples (or native-endian 16-bit ones) without copying them.
fn encode_png_bytes(
    bytes: &[u8],
    width: u32,
    height: u32,
    color: image::ExtendedColorType,
    name: &str,
) -> Result<Vec<u8>> {
    use image::ImageEncoder;
    let mut out = Vec::new();
    // `PngEncoder::new` compresses fast (depth and label files are written
    // per frame).
    PngEncoder::new(&mut out)
        .write_image(bytes, width, height, color)
        .map_err(|e| RgbdError::ImageEncode { name: name.to_owned(), source: Box::new(e) })?;
    Ok(out)
}

/// Decodes a 16-bit grayscale depth image held in memory (PNG, or any
/// 16-bit grayscale format `image` reads).
///
/// # Errors
/// [`RgbdError::ImageDecode`] for a corrupt or truncated stream,
/// [`RgbdError::UnsupportedPixelFormat`] unless it is 16-bit grayscale,
/// [`RgbdError::InvalidArgument`] for a bad scale.
pub fn decode_depth_png(bytes: &[u8], encoding: DepthEncoding, name: &str) -> Result<DepthImage> {
    encoding.check()?;
    match decode(bytes, name, None)? {
        DynamicImage::ImageLuma16(raw) => DepthImage::from_luma16(&raw, encoding),
        other => Err(unsupported(name, "16-bit grayscale depth", &other)),
    }
}

/// Reads a 16-bit grayscale depth PNG.
///
/// # Errors
/// As [`decode_depth_png`], plus [`RgbdError::Io`].
pub fn read_depth_png(path: impl AsRef<Path>, encoding: DepthEncoding) -> Result<DepthImage> {
    let path = path.as_ref();
    decode_depth_png(&read_file(path)?, encoding, &path.display().to_string())
}

/// Encodes a depth image as a 16-bit grayscale PNG.
///
/// # Errors
/// [`RgbdError::DepthOutOfRange`] for the first depth that does not fit in
/// the encoding (e.g. above 65.535 m in millimetres) — never a silent clamp.
pub fn encode_depth_png(depth: &DepthImage, encoding: DepthEncoding) -> Result<Vec<u8>> {
    encode_png(&depth.to_luma16(encoding)?, "<depth>")
}

/// Writes a depth image as a 16-bit grayscale PNG.
///
/// # Errors
/// As [`encode_depth_png`], plus [`RgbdError::Io`].
pub fn write_depth_png(path: impl AsRef<Path>, depth: &DepthImage, encoding: DepthEncoding) -> Result<()> {
    write_file(path.as_ref(), &encode_depth_png(depth, encoding)?)
}

/// Decodes a colour image held in memory: PNG or JPEG (and whatever else
/// `image` was built with), 8- or 16-bit RGB or RGBA, palette, or 8-bit grey.
/// Alpha is dropped, grey replicated, 16-bit values rounded to 8 bits.
///
/// # Errors
/// [`RgbdError::ImageDecode`] for a corrupt stream,
/// [`RgbdError::UnsupportedPixelFormat`] for 16-bit or float single-channel
/// images (depth or ids, not colour).
pub fn decode_rgb(bytes: &[u8], name: &str) -> Result<RgbImage> {
    to_rgb(decode(bytes, name, None)?, name)
}

/// The colour reading of `image` (see [`decode_rgb`]).
fn to_rgb(image: DynamicImage, name: &str) -> Result<RgbImage> {
    match image {
        DynamicImage::ImageLuma16(_) | DynamicImage::ImageLumaA16(_) => {
            Err(unsupported(name, "colour, or 8-bit grey", &image))
        }
        DynamicImage::ImageRgb8(rgb) => Ok(RgbImage::from(rgb)),
        other => Ok(RgbImage::from(other.to_rgb8())),
    }
}

/// Reads a colour image, see [`decode_rgb`].
///
/// # Errors
/// As [`decode_rgb`], plus [`RgbdError::Io`].
pub fn read_rgb(path: impl AsRef<Path>) -> Result<RgbImage> {
    let path = path.as_ref();
    decode_rgb(&read_file(path)?, &path.display().to_string())
}

/// Reads an image as 8-bit grey (stereo input): grey images as they are,
/// colour through the BT.601 luma ([`GrayImage::from_rgb`]).
///
/// # Errors
/// As [`decode_rgb`], plus [`RgbdError::Io`].
pub fn read_luma(path: impl AsRef<Path>) -> Result<GrayImage> {
    let path = path.as_ref();
    let name = path.display().to_string();
    match decode(&read_file(path)?, &name, None)? {
        DynamicImage::ImageLuma8(g) => Ok(GrayImage::from(g)),
        other => Ok(GrayImage::from_rgb(&to_rgb(other, &name)?)),
    }
}

/// Writes an RGB image as an 8-bit PNG.
///
/// # Errors
/// [`RgbdError::Io`] or [`RgbdError::ImageEncode`].
pub fn write_rgb_png(path: impl AsRef<Path>, image: &RgbImage) -> Result<()> {
    write_file(path.as_ref(), &encode_rgb_png(image)?)
}

/// Encodes an RGB image as a PNG in memory.
///
/// # Errors
/// [`RgbdError::ImageEncode`].
pub fn encode_rgb_png(image: &RgbImage) -> Result<Vec<u8>> {
    encode_png_bytes(image.as_raw(), image.width(), image.height(), image::ExtendedColorType::Rgb8, "<rgb>")
}

/// Reads an 8-bit single-channel PNG (label images, masks).
///
/// # Errors
/// [`RgbdError::Io`], [`RgbdError::ImageDecode`], or
/// [`RgbdError::UnsupportedPixelFormat`] unless it is 8-bit grayscale.
pub fn read_gray8_png(path: impl AsRef<Path>) -> Result<GrayImage> {
    let path = path.as_ref();
    decode_gray8_png(&read_file(path)?, &path.display().to_string(), None)
}

/// Decodes an 8-bit single-channel image (PNG for labels: lossless) held in
/// memory. With `expected_size`, a stream whose header declares another size
/// is refused before any pixel buffer is allocated (for untrusted input).
///
/// # Errors
/// [`RgbdError::ImageDecode`] for a corrupt stream, [`RgbdError::SizeMismatch`]
/// for another size than expected, [`RgbdError::UnsupportedPixelFormat`]
/// unless it is 8-bit grayscale.
pub fn decode_gray8_png(bytes: &[u8], name: &str, expected_size: Option<(u32, u32)>) -> Result<GrayImage> {
    match decode(bytes, name, expected_size)? {
        DynamicImage::ImageLuma8(g) => Ok(GrayImage::from(g)),
        other => Err(unsupported(name, "8-bit grayscale", &other)),
    }
}

/// Encodes an 8-bit single-channel PNG in memory.
///
/// # Errors
/// [`RgbdError::BufferLength`] if `data` does not match the size,
/// [`RgbdError::ImageEncode`].
pub fn encode_gray8_png(image: &GrayImage) -> Result<Vec<u8>> {
    crate::image::check_len("gray image", image.width, image.height, image.data.len())?;
    encode_png_bytes(&image.data, image.width, image.height, image::ExtendedColorType::L8, "<gray>")
}

/// Encodes 16-bit single-channel values (e.g. segment ids) as a PNG in
/// memory.
///
/// # Errors
/// [`RgbdError::BufferLength`] if `data` does not match the size,
/// [`RgbdError::ImageEncode`].
pub fn encode_gray16_png(width: u32, height: u32, data: &[u16]) -> Result<Vec<u8>> {
    crate::image::check_len("16-bit image", width, height, data.len())?;
    let buffer = ImageBuffer::<Luma<u16>, _>::from_raw(width, height, data.to_vec())
        .expect("length checked against the size above");
    encode_png(&buffer, "<gray16>")
}

/// Decodes a 16-bit single-channel PNG (e.g. segment ids) held in memory:
/// width, height and the row-major values.
///
/// # Errors
/// [`RgbdError::ImageDecode`] for a corrupt stream,
/// [`RgbdError::UnsupportedPixelFormat`] unless it is 16-bit grayscale.
pub fn decode_gray16_png(bytes: &[u8], name: &str) -> Result<(u32, u32, Vec<u16>)> {
    match decode(bytes, name, None)? {
        DynamicImage::ImageLuma16(g) => Ok((g.width(), g.height(), g.into_raw())),
        other => Err(unsupported(name, "16-bit grayscale", &other)),
    }
}

/// Writes an 8-bit single-channel PNG.
///
/// # Errors
/// [`RgbdError::BufferLength`] if `data` does not match the size,
/// [`RgbdError::Io`] or [`RgbdError::ImageEncode`].
pub fn write_gray8_png(path: impl AsRef<Path>, image: &GrayImage) -> Result<()> {
    write_file(path.as_ref(), &encode_gray8_png(image)?)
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
            assert!(decode_rgb(&png, "huge.png").is_err());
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

    fn png_of<P>(image: ImageBuffer<P, Vec<P::Subpixel>>) -> Vec<u8>
    where
        P: image::PixelWithColorType,
        [P::Subpixel]: image::EncodableLayout,
    {
        encode_png(&image, "x").unwrap()
    }

    #[test]
    fn malformed_pngs_are_typed_errors() {
        let bytes = encode_depth_png(&sample(), DepthEncoding::MILLIMETRES).unwrap();
        // Truncated at several points, including inside the header.
        for cut in [0, 5, 20, 40, bytes.len() / 2, bytes.len() - 13] {
            let r = decode_depth_png(&bytes[..cut], DepthEncoding::MILLIMETRES, "cut");
            assert!(matches!(r, Err(RgbdError::ImageDecode { .. })), "cut {cut}: {r:?}");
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
        let rgb = png_of(image::RgbImage::new(2, 2));
        match decode_depth_png(&rgb, DepthEncoding::MILLIMETRES, "rgb") {
            Err(RgbdError::UnsupportedPixelFormat { found, .. }) => assert!(found.contains("Rgb8"), "{found}"),
            other => panic!("{other:?}"),
        }
        let gray8 = png_of(image::GrayImage::new(2, 2));
        assert!(matches!(
            decode_depth_png(&gray8, DepthEncoding::MILLIMETRES, "g8"),
            Err(RgbdError::UnsupportedPixelFormat { .. })
        ));
        // And 16-bit grey (depth, ids) is not colour, nor labels.
        assert!(matches!(decode_rgb(&bytes, "d16"), Err(RgbdError::UnsupportedPixelFormat { .. })));
        assert!(matches!(decode_gray8_png(&bytes, "d16", None), Err(RgbdError::UnsupportedPixelFormat { .. })));
    }

    #[test]
    fn colour_conversions() {
        let rgba = png_of(image::RgbaImage::from_raw(1, 2, vec![1, 2, 3, 4, 5, 6, 7, 8]).unwrap());
        assert_eq!(decode_rgb(&rgba, "rgba").unwrap().as_raw(), &[1, 2, 3, 5, 6, 7]);
        let gray = png_of(image::GrayImage::from_raw(2, 1, vec![9, 200]).unwrap());
        assert_eq!(decode_rgb(&gray, "g").unwrap().as_raw(), &[9, 9, 9, 200, 200, 200]);
        // 16-bit colour rounds to 8 bits (65535 → 255, 257 · 100 → 100).
        let rgb16 = png_of(ImageBuffer::<image::Rgb<u16>, _>::from_raw(1, 1, vec![65535, 25700, 0]).unwrap());
        assert_eq!(decode_rgb(&rgb16, "rgb16").unwrap().as_raw(), &[255, 100, 0]);
    }

    #[cfg(feature = "jpeg")]
    #[test]
    fn jpeg_colour_decodes() {
        // A flat colour survives JPEG's quantisation to within a few levels.
        let flat = image::RgbImage::from_pixel(16, 16, image::Rgb([200, 40, 90]));
        let mut jpeg = Cursor::new(Vec::new());
        flat.write_with_encoder(image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 95)).unwrap();
        let rgb = decode_rgb(jpeg.get_ref(), "flat.jpg").unwrap();
        assert_eq!((rgb.width(), rgb.height()), (16, 16));
        for (a, b) in rgb.as_raw().iter().zip(flat.as_raw()) {
            assert!(a.abs_diff(*b) <= 4, "{a} vs {b}");
        }
        // The same file with its frame header (SOF0) claiming a larger image
        // is refused before the decoder allocates it.
        let bytes = jpeg.into_inner();
        let sof = bytes.windows(2).position(|w| w == [0xFF, 0xC0]).expect("baseline JPEG");
        // 60000² is over the size limit; 4000² (48 MB), 1000² (3 MB) and the
        // fuzzer's slow unit (65517 × 250 from 1.6 kB) are more than a JPEG
        // of this length can code.
        for (w, h) in [(60_000u16, 60_000u16), (4000, 4000), (1000, 1000), (65517, 250)] {
            let mut big = bytes.clone();
            big[sof + 5..sof + 7].copy_from_slice(&h.to_be_bytes());
            big[sof + 7..sof + 9].copy_from_slice(&w.to_be_bytes());
            let e = decode_rgb(&big, "big.jpg").unwrap_err().to_string();
            assert!(e.contains(&format!("{w} × {h}")), "{e}");
        }
    }

    #[test]
    fn gray16_round_trips() {
        let png = encode_gray16_png(3, 1, &[0, 513, 65535]).unwrap();
        assert_eq!(decode_gray16_png(&png, "ids").unwrap(), (3, 1, vec![0, 513, 65535]));
        assert!(matches!(encode_gray16_png(2, 2, &[0; 3]), Err(RgbdError::BufferLength { .. })));
    }
}
