//! Depth and colour images, and the RGB-D frame that pairs them.

use nalgebra::Isometry3;

use crate::camera::CameraIntrinsics;
use crate::error::{Result, RgbdError};
use crate::transform::check_isometry;

/// A depth image in metres, row-major, `f32`.
///
/// **Missing depth is `0.0`**; every stored value is finite and `>= 0`
/// (constructors reject NaN, infinities and negative values), so sums and
/// comparisons over a depth image never meet a NaN. Depth is the z
/// coordinate in the camera frame, not the distance along the ray.
///
/// ```
/// use rgbd_fusion::DepthImage;
/// let mut d = DepthImage::zeros(4, 3);
/// d.set(1, 2, 0.75)?;
/// assert_eq!(d.get(1, 2), Some(0.75));
/// assert_eq!(d.get(0, 0), None); // missing
/// assert!(d.set(0, 0, f32::NAN).is_err());
/// # Ok::<(), rgbd_fusion::RgbdError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    width: u32,
    height: u32,
    data: Vec<f32>,
}

impl DepthImage {
    /// The sub-image `crop`.
    ///
    /// # Errors
    /// [`RgbdError::InvalidArgument`] for a crop that is empty or leaves the image.
    pub fn cropped(&self, crop: Crop) -> Result<Self> {
        Ok(Self { width: crop.width, height: crop.height, data: crop.apply(&self.data, self.width, self.height, 1)? })
    }

    /// An image with every pixel missing.
    pub fn zeros(width: u32, height: u32) -> Self {
        DepthImage { width, height, data: vec![0.0; width as usize * height as usize] }
    }

    /// Wraps a row-major buffer of depths in metres.
    ///
    /// # Errors
    /// [`RgbdError::BufferLength`] if `data.len() != width * height`;
    /// [`RgbdError::InvalidDepth`] at the first NaN, infinite or negative
    /// value (use [`from_vec_sanitized`](Self::from_vec_sanitized) to turn
    /// those into missing depth instead).
    pub fn from_vec(width: u32, height: u32, data: Vec<f32>) -> Result<Self> {
        check_len("depth image", width, height, data.len())?;
        if let Some(i) = data.iter().position(|d| !(d.is_finite() && *d >= 0.0)) {
            return Err(RgbdError::InvalidDepth {
                x: (i % width as usize) as u32,
                y: (i / width as usize) as u32,
                value: data[i],
            });
        }
        Ok(DepthImage { width, height, data })
    }

    /// Like [`from_vec`](Self::from_vec) but maps NaN, infinite and negative
    /// values to missing (`0.0`). Returns the image and how many values were
    /// replaced.
    ///
    /// # Errors
    /// [`RgbdError::BufferLength`] on a size mismatch.
    pub fn from_vec_sanitized(width: u32, height: u32, mut data: Vec<f32>) -> Result<(Self, usize)> {
        check_len("depth image", width, height, data.len())?;
        let mut replaced = 0;
        for d in &mut data {
            if !(d.is_finite() && *d >= 0.0) {
                *d = 0.0;
                replaced += 1;
            }
        }
        Ok((DepthImage { width, height, data }, replaced))
    }

    /// Builds an image from a function of `(x, y)`; non-finite or negative
    /// results become missing depth.
    pub fn from_fn(width: u32, height: u32, mut f: impl FnMut(u32, u32) -> f32) -> Self {
        let mut data = Vec::with_capacity(width as usize * height as usize);
        for y in 0..height {
            for x in 0..width {
                let d = f(x, y);
                data.push(if d.is_finite() && d >= 0.0 { d } else { 0.0 });
            }
        }
        DepthImage { width, height, data }
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }
    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }
    /// The row-major depths in metres (`0.0` = missing).
    pub fn as_slice(&self) -> &[f32] {
        &self.data
    }
    /// Consumes the image, returning its buffer.
    pub fn into_vec(self) -> Vec<f32> {
        self.data
    }

    /// Depth at `(x, y)` in metres, or `None` when missing or out of bounds.
    pub fn get(&self, x: u32, y: u32) -> Option<f32> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let d = self.data[y as usize * self.width as usize + x as usize];
        (d > 0.0).then_some(d)
    }

    /// Sets the depth at `(x, y)`; `0.0` marks it missing.
    ///
    /// # Errors
    /// [`RgbdError::InvalidArgument`] out of bounds, [`RgbdError::InvalidDepth`]
    /// for NaN, infinite or negative depth.
    pub fn set(&mut self, x: u32, y: u32, depth_m: f32) -> Result<()> {
        if x >= self.width || y >= self.height {
            return Err(RgbdError::InvalidArgument(format!(
                "pixel ({x}, {y}) outside {}x{} depth image",
                self.width, self.height
            )));
        }
        if !(depth_m.is_finite() && depth_m >= 0.0) {
            return Err(RgbdError::InvalidDepth { x, y, value: depth_m });
        }
        self.data[y as usize * self.width as usize + x as usize] = depth_m;
        Ok(())
    }

    /// Number of pixels with valid (non-zero) depth.
    pub fn valid_count(&self) -> usize {
        self.data.iter().filter(|&&d| d > 0.0).count()
    }

    /// Checks that this image is `width × height`.
    ///
    /// # Errors
    /// [`RgbdError::SizeMismatch`] naming `what`.
    pub fn check_size(&self, width: u32, height: u32, what: &str) -> Result<()> {
        check_size(what, (width, height), (self.width, self.height))
    }

    /// Crate-internal constructor for buffers already known to be valid.
    pub(crate) fn from_valid_vec(width: u32, height: u32, data: Vec<f32>) -> Self {
        debug_assert_eq!(data.len(), width as usize * height as usize);
        debug_assert!(data.iter().all(|d| d.is_finite() && *d >= 0.0));
        DepthImage { width, height, data }
    }
}

/// ITU-R BT.601 luma of an 8-bit RGB pixel, on the 0–255 scale
/// (`0.299 R + 0.587 G + 0.114 B`): the one grey conversion of the
/// workspace (stereo input, TGV guides, grey PNGs).
///
/// ```
/// assert_eq!(rgbd_fusion::luma_bt601([255, 255, 255]), 255.0);
/// assert!((rgbd_fusion::luma_bt601([0, 255, 0]) - 149.685).abs() < 1e-3);
/// ```
pub fn luma_bt601(p: [u8; 3]) -> f32 {
    0.299 * p[0] as f32 + 0.587 * p[1] as f32 + 0.114 * p[2] as f32
}

/// A per-pixel class map, row-major: 0 = background, `k ≥ 1` = the
/// 1-based index into a class list (the toolbox convention, stored on disk
/// as 6 × k).
///
/// ```
/// use rgbd_fusion::ClassMap;
/// let m = ClassMap::new(3, 2, vec![0, 1, 1, 0, 2, 0])?;
/// assert_eq!(m.get(2, 0), Some(1));
/// assert_eq!(m.count(1), 2);
/// assert!(ClassMap::new(3, 2, vec![0; 5]).is_err());
/// # Ok::<(), rgbd_fusion::RgbdError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ClassMap {
    width: u32,
    height: u32,
    data: Vec<u16>,
}

impl ClassMap {
    /// The sub-image `crop`.
    ///
    /// # Errors
    /// [`RgbdError::InvalidArgument`] for a crop that is empty or leaves the image.
    pub fn cropped(&self, crop: Crop) -> Result<Self> {
        Ok(Self { width: crop.width, height: crop.height, data: crop.apply(&self.data, self.width, self.height, 1)? })
    }

    /// Wraps `width · height` class values.
    ///
    /// # Errors
    /// [`RgbdError::BufferLength`] on a size mismatch.
    pub fn new(width: u32, height: u32, data: Vec<u16>) -> Result<Self> {
        let expected = width as usize * height as usize;
        if data.len() != expected {
            return Err(RgbdError::BufferLength { what: "class map".into(), expected, found: data.len() });
        }
        Ok(Self { width, height, data })
    }

    /// All background.
    pub fn background(width: u32, height: u32) -> Self {
        Self { width, height, data: vec![0; width as usize * height as usize] }
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Row-major values.
    pub fn as_slice(&self) -> &[u16] {
        &self.data
    }

    /// The row-major values, without copying.
    pub fn into_vec(self) -> Vec<u16> {
        self.data
    }

    /// The value at `(x, y)`, `None` outside the image.
    pub fn get(&self, x: u32, y: u32) -> Option<u16> {
        (x < self.width && y < self.height).then(|| self.data[(y * self.width + x) as usize])
    }

    /// Pixels of class `k`.
    pub fn count(&self, k: u16) -> usize {
        self.data.iter().filter(|&&v| v == k).count()
    }

    /// The largest class value present (0 for an all-background map).
    pub fn max_class(&self) -> u16 {
        self.data.iter().copied().max().unwrap_or(0)
    }

    /// Mirrored left–right.
    pub fn flipped_x(&self) -> Self {
        Self { width: self.width, height: self.height, data: mirrored_rows(&self.data, self.width, 1) }
    }
}

/// An 8-bit RGB image, row-major, interleaved `R G B`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RgbImage {
    width: u32,
    height: u32,
    data: Vec<u8>,
}

impl RgbImage {
    /// The sub-image `crop`.
    ///
    /// # Errors
    /// [`RgbdError::InvalidArgument`] for a crop that is empty or leaves the image.
    pub fn cropped(&self, crop: Crop) -> Result<Self> {
        Ok(Self { width: crop.width, height: crop.height, data: crop.apply(&self.data, self.width, self.height, 3)? })
    }

    /// A black image.
    pub fn new_black(width: u32, height: u32) -> Self {
        RgbImage { width, height, data: vec![0; 3 * width as usize * height as usize] }
    }

    /// Wraps an interleaved RGB buffer of `3 * width * height` bytes.
    ///
    /// # Errors
    /// [`RgbdError::BufferLength`] on a size mismatch.
    pub fn from_vec(width: u32, height: u32, data: Vec<u8>) -> Result<Self> {
        let expected = 3 * width as usize * height as usize;
        if data.len() != expected {
            return Err(RgbdError::BufferLength { what: "RGB image".into(), expected, found: data.len() });
        }
        Ok(RgbImage { width, height, data })
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }
    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }
    /// The interleaved RGB bytes.
    pub fn as_raw(&self) -> &[u8] {
        &self.data
    }
    /// Mutable interleaved RGB bytes (every byte value is valid).
    pub fn as_raw_mut(&mut self) -> &mut [u8] {
        &mut self.data
    }
    /// Consumes the image, returning its buffer.
    pub fn into_raw(self) -> Vec<u8> {
        self.data
    }
    /// Mirrored left–right (as [`ClassMap::flipped_x`], so a frame's image
    /// and labels mirror together).
    pub fn flipped_x(&self) -> Self {
        Self { width: self.width, height: self.height, data: mirrored_rows(&self.data, self.width, 3) }
    }
    /// BT.601 luma of every pixel on the 0–1 scale, row-major (a TGV guide).
    pub fn luma_unit(&self) -> Vec<f32> {
        self.data.chunks_exact(3).map(|p| luma_bt601([p[0], p[1], p[2]]) / 255.0).collect()
    }

    /// The colour at `(x, y)`, or `None` out of bounds.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = 3 * (y as usize * self.width as usize + x as usize);
        Some([self.data[i], self.data[i + 1], self.data[i + 2]])
    }
    /// Sets the colour at `(x, y)`; out-of-bounds writes are ignored and
    /// reported by returning `false`.
    pub fn put_pixel(&mut self, x: u32, y: u32, rgb: [u8; 3]) -> bool {
        if x >= self.width || y >= self.height {
            return false;
        }
        let i = 3 * (y as usize * self.width as usize + x as usize);
        self.data[i..i + 3].copy_from_slice(&rgb);
        true
    }
}

/// A registered pair of colour and depth images with their cameras.
///
/// Invariants checked at construction: each image matches its intrinsics'
/// size and `color_from_depth` is finite.
#[derive(Debug, Clone)]
pub struct RgbdFrame {
    color: RgbImage,
    depth: DepthImage,
    color_intrinsics: CameraIntrinsics,
    depth_intrinsics: CameraIntrinsics,
    color_from_depth: Isometry3<f64>,
}

impl RgbdFrame {
    /// Pairs colour and depth images.
    ///
    /// # Errors
    /// [`RgbdError::SizeMismatch`] if an image does not match its intrinsics,
    /// [`RgbdError::NonFinite`] for a NaN transform.
    pub fn new(
        color: RgbImage,
        color_intrinsics: CameraIntrinsics,
        depth: DepthImage,
        depth_intrinsics: CameraIntrinsics,
        color_from_depth: Isometry3<f64>,
    ) -> Result<Self> {
        check_size(
            "colour image vs colour intrinsics",
            (color_intrinsics.width(), color_intrinsics.height()),
            (color.width(), color.height()),
        )?;
        depth.check_size(depth_intrinsics.width(), depth_intrinsics.height(), "depth image vs depth intrinsics")?;
        check_isometry(&color_from_depth, "color_from_depth")?;
        Ok(RgbdFrame { color, depth, color_intrinsics, depth_intrinsics, color_from_depth })
    }

    /// The colour image.
    pub fn color(&self) -> &RgbImage {
        &self.color
    }
    /// The depth image, in the depth camera.
    pub fn depth(&self) -> &DepthImage {
        &self.depth
    }
    /// Intrinsics of the colour camera.
    pub fn color_intrinsics(&self) -> &CameraIntrinsics {
        &self.color_intrinsics
    }
    /// Intrinsics of the depth camera.
    pub fn depth_intrinsics(&self) -> &CameraIntrinsics {
        &self.depth_intrinsics
    }
    /// Transform from the depth camera frame to the colour camera frame.
    pub fn color_from_depth(&self) -> &Isometry3<f64> {
        &self.color_from_depth
    }

    /// The depth registered into the colour camera (see
    /// [`crate::reproject_depth`]), with default options.
    ///
    /// # Errors
    /// As [`crate::reproject_depth`].
    pub fn registered_depth(&self) -> Result<DepthImage> {
        crate::reproject::reproject_depth(
            &self.depth,
            &self.depth_intrinsics,
            &self.color_intrinsics,
            &self.color_from_depth,
            &crate::reproject::ReprojectOptions::default(),
        )
    }
}

/// A crop rectangle: top-left pixel and size.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Crop {
    /// First column.
    pub x0: u32,
    /// First row.
    pub y0: u32,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

impl Crop {
    fn check(&self, width: u32, height: u32) -> Result<()> {
        let fits = self.width > 0
            && self.height > 0
            && self.x0.checked_add(self.width).is_some_and(|e| e <= width)
            && self.y0.checked_add(self.height).is_some_and(|e| e <= height);
        if !fits {
            return Err(RgbdError::InvalidArgument(format!(
                "crop {}x{}+{}+{} does not fit in {width}x{height}",
                self.width, self.height, self.x0, self.y0
            )));
        }
        Ok(())
    }

    /// The rows of `data` (`channels` values per pixel, `width` pixels per row) inside the crop.
    fn apply<T: Copy>(&self, data: &[T], width: u32, height: u32, channels: usize) -> Result<Vec<T>> {
        self.check(width, height)?;
        let (w, c) = (width as usize, channels);
        let mut out = Vec::with_capacity(self.width as usize * self.height as usize * c);
        for y in self.y0 as usize..(self.y0 + self.height) as usize {
            let row = (y * w + self.x0 as usize) * c;
            out.extend_from_slice(&data[row..row + self.width as usize * c]);
        }
        Ok(out)
    }
}

/// Row-major pixels of `channels` values each, every row of `width` pixels
/// mirrored left–right (the pixels' own channel order kept).
fn mirrored_rows<T: Copy>(data: &[T], width: u32, channels: usize) -> Vec<T> {
    let row_len = width as usize * channels;
    let mut out = Vec::with_capacity(data.len());
    if row_len > 0 {
        for row in data.chunks_exact(row_len) {
            out.extend(row.chunks_exact(channels).rev().flatten());
        }
    }
    out
}

/// The 4-neighbours (left, right, up, down) of pixel `i` inside a `w × h`
/// row-major image.
pub(crate) fn neighbours4(i: usize, w: usize, h: usize) -> impl Iterator<Item = usize> {
    let (x, y) = (i % w, i / w);
    [(x > 0).then(|| i - 1), (x + 1 < w).then(|| i + 1), (y > 0).then(|| i - w), (y + 1 < h).then(|| i + w)]
        .into_iter()
        .flatten()
}

pub(crate) fn check_len(what: &str, width: u32, height: u32, len: usize) -> Result<()> {
    let expected = width as usize * height as usize;
    if len != expected {
        return Err(RgbdError::BufferLength { what: what.into(), expected, found: len });
    }
    Ok(())
}

pub(crate) fn check_size(what: &str, expected: (u32, u32), found: (u32, u32)) -> Result<()> {
    if expected != found {
        return Err(RgbdError::SizeMismatch {
            what: what.into(),
            expected_width: expected.0,
            expected_height: expected.1,
            found_width: found.0,
            found_height: found.1,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crops_keep_the_pixels_and_reject_what_does_not_fit() {
        let rgb = RgbImage::from_vec(3, 2, (0..18).collect()).unwrap();
        let c = Crop { x0: 1, y0: 1, width: 2, height: 1 };
        assert_eq!(rgb.cropped(c).unwrap().as_raw(), &[12, 13, 14, 15, 16, 17]);
        let d = DepthImage::from_vec(3, 2, (0..6).map(|v| v as f32).collect()).unwrap();
        assert_eq!(d.cropped(c).unwrap().as_slice(), &[4.0, 5.0]);
        let l = ClassMap::new(3, 2, vec![0, 1, 2, 3, 4, 5]).unwrap();
        assert_eq!(l.cropped(Crop { x0: 0, y0: 0, width: 1, height: 2 }).unwrap().as_slice(), &[0, 3]);
        assert!(d.cropped(Crop { x0: 2, y0: 0, width: 2, height: 1 }).is_err());
        assert!(d.cropped(Crop { x0: 0, y0: 0, width: 0, height: 1 }).is_err());
    }

    #[test]
    fn colour_and_labels_mirror_together() {
        let rgb = RgbImage::from_vec(3, 2, (0..18).collect()).unwrap();
        let flipped = rgb.flipped_x();
        assert_eq!(flipped.as_raw(), &[6, 7, 8, 3, 4, 5, 0, 1, 2, 15, 16, 17, 12, 13, 14, 9, 10, 11]);
        assert_eq!(flipped.flipped_x(), rgb);
        let labels = ClassMap::new(3, 2, vec![1, 2, 3, 4, 5, 6]).unwrap();
        assert_eq!(labels.flipped_x().as_slice(), &[3, 2, 1, 6, 5, 4]);
        for y in 0..2 {
            for x in 0..3 {
                assert_eq!(flipped.pixel(2 - x, y), rgb.pixel(x, y));
            }
        }
        let empty = RgbImage::new_black(0, 4);
        assert_eq!(empty.flipped_x(), empty);
    }

    #[test]
    fn depth_rejects_bad_values() {
        assert!(matches!(DepthImage::from_vec(2, 2, vec![0.0; 3]), Err(RgbdError::BufferLength { .. })));
        match DepthImage::from_vec(2, 2, vec![0.0, 1.0, -1.0, 0.5]) {
            Err(RgbdError::InvalidDepth { x: 0, y: 1, .. }) => {}
            other => panic!("{other:?}"),
        }
        assert!(DepthImage::from_vec(1, 1, vec![f32::NAN]).is_err());
        let (d, n) = DepthImage::from_vec_sanitized(3, 1, vec![f32::NAN, 2.0, f32::NEG_INFINITY]).unwrap();
        assert_eq!((d.as_slice(), n), (&[0.0, 2.0, 0.0][..], 2));
        assert_eq!(d.valid_count(), 1);
    }

    #[test]
    fn frame_checks_sizes() {
        let ci = CameraIntrinsics::new(500.0, 500.0, 3.5, 2.5, 8, 6).unwrap();
        let di = CameraIntrinsics::new(400.0, 400.0, 1.5, 1.5, 4, 4).unwrap();
        let ok = RgbdFrame::new(RgbImage::new_black(8, 6), ci, DepthImage::zeros(4, 4), di, Isometry3::identity());
        assert!(ok.is_ok());
        let bad = RgbdFrame::new(RgbImage::new_black(8, 6), ci, DepthImage::zeros(4, 3), di, Isometry3::identity());
        assert!(matches!(bad, Err(RgbdError::SizeMismatch { .. })));
        let mut t = Isometry3::identity();
        t.translation.vector.y = f64::NAN;
        let nan = RgbdFrame::new(RgbImage::new_black(8, 6), ci, DepthImage::zeros(4, 4), di, t);
        assert!(matches!(nan, Err(RgbdError::NonFinite { .. })));
    }
}
