//! Conversions to and from the `image` crate's buffers and (feature
//! `ndarray`) `ndarray` views.
//!
//! Moves between this crate's images and `image::ImageBuffer`s hand the
//! pixel `Vec` over without copying (both are row-major and interleaved);
//! only the metric ↔ 16-bit depth conversions, which change the values,
//! copy.
//!
//! ```
//! use rgbd_fusion::io::DepthEncoding;
//! use rgbd_fusion::{DepthImage, RgbImage};
//!
//! // A robot's own `image` buffers in, ours out, no copy.
//! let camera = image::RgbImage::from_pixel(4, 3, image::Rgb([10, 20, 30]));
//! let rgb = RgbImage::from(camera);
//! assert_eq!(rgb.pixel(3, 2), Some([10, 20, 30]));
//! let back: image::RgbImage = rgb.into();
//! assert_eq!(back.dimensions(), (4, 3));
//!
//! // Millimetre depth from a driver, as `Luma<u16>`.
//! let mm = image::ImageBuffer::from_fn(4, 3, |x, _| image::Luma([if x == 0 { 0u16 } else { 1500 }]));
//! let depth = DepthImage::from_luma16(&mm, DepthEncoding::MILLIMETRES)?;
//! assert_eq!((depth.get(0, 0), depth.get(1, 0)), (None, Some(1.5)));
//! assert_eq!(depth.to_luma16(DepthEncoding::MILLIMETRES)?, mm);
//! # Ok::<(), rgbd_fusion::RgbdError>(())
//! ```

use image::{ImageBuffer, Luma};

use crate::error::{Result, RgbdError};
use crate::image::{ClassMap, DepthImage, RgbImage, check_len};
use crate::io::{DepthEncoding, GrayImage};

/// Depth in metres as an `image` buffer (`0.0` = missing).
pub type DepthBuffer = ImageBuffer<Luma<f32>, Vec<f32>>;
/// 16-bit single-channel `image` buffer: stored depth units or class ids.
pub type Luma16Buffer = ImageBuffer<Luma<u16>, Vec<u16>>;

/// The first `len` elements of `data` (an `ImageBuffer` may hold a longer
/// container than its pixels need).
fn exact<T>(mut data: Vec<T>, len: usize) -> Vec<T> {
    data.truncate(len);
    data
}

fn pixels(width: u32, height: u32) -> usize {
    width as usize * height as usize
}

impl From<image::RgbImage> for RgbImage {
    fn from(image: image::RgbImage) -> Self {
        let (w, h) = image.dimensions();
        RgbImage::from_vec(w, h, exact(image.into_raw(), 3 * pixels(w, h)))
            .expect("an ImageBuffer holds at least its pixels")
    }
}

impl From<RgbImage> for image::RgbImage {
    fn from(image: RgbImage) -> Self {
        let (w, h) = (image.width(), image.height());
        image::RgbImage::from_raw(w, h, image.into_raw()).expect("an RgbImage holds exactly its pixels")
    }
}

impl From<image::GrayImage> for GrayImage {
    fn from(image: image::GrayImage) -> Self {
        let (width, height) = image.dimensions();
        GrayImage { width, height, data: exact(image.into_raw(), pixels(width, height)) }
    }
}

impl TryFrom<GrayImage> for image::GrayImage {
    type Error = RgbdError;

    /// # Errors
    /// [`RgbdError::BufferLength`] when `data` does not hold `width × height`
    /// values (the fields are public).
    fn try_from(image: GrayImage) -> Result<Self> {
        check_len("gray image", image.width, image.height, image.data.len())?;
        Ok(image::GrayImage::from_raw(image.width, image.height, image.data).expect("length checked"))
    }
}

impl From<DepthImage> for DepthBuffer {
    fn from(depth: DepthImage) -> Self {
        let (w, h) = (depth.width(), depth.height());
        DepthBuffer::from_raw(w, h, depth.into_vec()).expect("a DepthImage holds exactly its pixels")
    }
}

impl TryFrom<DepthBuffer> for DepthImage {
    type Error = RgbdError;

    /// # Errors
    /// [`RgbdError::InvalidDepth`] at the first NaN, infinite or negative
    /// value (see [`DepthImage::from_vec`]).
    fn try_from(buffer: DepthBuffer) -> Result<Self> {
        let (w, h) = buffer.dimensions();
        DepthImage::from_vec(w, h, exact(buffer.into_raw(), pixels(w, h)))
    }
}

impl DepthImage {
    /// Depth from stored 16-bit values (e.g. a driver's millimetre
    /// `Luma<u16>` image; 0 = missing).
    ///
    /// # Errors
    /// [`RgbdError::InvalidArgument`] for a scale that is not finite and
    /// positive.
    pub fn from_luma16(raw: &Luma16Buffer, encoding: DepthEncoding) -> Result<Self> {
        encoding.check()?;
        let n = pixels(raw.width(), raw.height());
        // One lookup per pixel through a 65536-entry table.
        let lut: Vec<f32> = (0..=u16::MAX).map(|v| encoding.decode(v)).collect();
        let data = raw.as_raw()[..n].iter().map(|&v| lut[v as usize]).collect();
        Ok(DepthImage::from_valid_vec(raw.width(), raw.height(), data))
    }

    /// The stored 16-bit values of this depth in `encoding` (rounded to the
    /// nearest unit; missing depth is 0).
    ///
    /// # Errors
    /// [`RgbdError::DepthOutOfRange`] for the first depth that does not fit
    /// (e.g. above 65.535 m in millimetres) — never a silent clamp;
    /// [`RgbdError::InvalidArgument`] for a bad scale.
    pub fn to_luma16(&self, encoding: DepthEncoding) -> Result<Luma16Buffer> {
        encoding.check()?;
        let w = self.width() as usize;
        let mut out = Vec::with_capacity(self.as_slice().len());
        for (i, &z) in self.as_slice().iter().enumerate() {
            out.push(encoding.encode(z).ok_or_else(|| RgbdError::DepthOutOfRange {
                x: (i % w) as u32,
                y: (i / w) as u32,
                value_m: z,
                encoding: encoding.describe(),
            })?);
        }
        Ok(Luma16Buffer::from_raw(self.width(), self.height(), out).expect("one value per pixel"))
    }
}

impl From<ClassMap> for Luma16Buffer {
    fn from(map: ClassMap) -> Self {
        let (w, h) = (map.width(), map.height());
        Luma16Buffer::from_raw(w, h, map.into_vec()).expect("a ClassMap holds exactly its pixels")
    }
}

impl From<Luma16Buffer> for ClassMap {
    fn from(buffer: Luma16Buffer) -> Self {
        let (w, h) = buffer.dimensions();
        ClassMap::new(w, h, exact(buffer.into_raw(), pixels(w, h))).expect("an ImageBuffer holds at least its pixels")
    }
}

/// `ndarray` views (feature `ndarray`): shape `(height, width)` or
/// `(height, width, channels)`, row-major, borrowing the pixels.
///
/// ```
/// # #[cfg(feature = "ndarray")] {
/// use rgbd_fusion::DepthImage;
/// let d = DepthImage::from_fn(4, 3, |x, y| 1.0 + x as f32 + 10.0 * y as f32);
/// let v = d.view();
/// assert_eq!(v.dim(), (3, 4));
/// assert_eq!(v[[2, 1]], d.get(1, 2).unwrap());
/// # }
/// ```
#[cfg(feature = "ndarray")]
mod views {
    use ndarray::{ArrayView2, ArrayView3};

    use super::*;

    fn view2<T>(width: u32, height: u32, data: &[T]) -> ArrayView2<'_, T> {
        ArrayView2::from_shape((height as usize, width as usize), data).expect("one value per pixel")
    }

    impl DepthImage {
        /// The depths in metres as an `(height, width)` view (`0.0` = missing).
        pub fn view(&self) -> ArrayView2<'_, f32> {
            view2(self.width(), self.height(), self.as_slice())
        }

        /// Depth from a `(height, width)` array in metres (any memory layout;
        /// copied).
        ///
        /// # Errors
        /// As [`DepthImage::from_vec`]; [`RgbdError::InvalidArgument`] for a
        /// side over `u32::MAX`.
        pub fn from_array(array: ArrayView2<'_, f32>) -> Result<Self> {
            let (h, w) = array.dim();
            let side = |n: usize| {
                u32::try_from(n).map_err(|_| RgbdError::InvalidArgument(format!("array side {n} exceeds u32")))
            };
            DepthImage::from_vec(side(w)?, side(h)?, array.iter().copied().collect())
        }
    }

    impl RgbImage {
        /// The pixels as an `(height, width, 3)` view.
        pub fn view(&self) -> ArrayView3<'_, u8> {
            ArrayView3::from_shape((self.height() as usize, self.width() as usize, 3), self.as_raw())
                .expect("three values per pixel")
        }
    }

    impl ClassMap {
        /// The class ids as an `(height, width)` view.
        pub fn view(&self) -> ArrayView2<'_, u16> {
            view2(self.width(), self.height(), self.as_slice())
        }
    }

    impl GrayImage {
        /// The values as an `(height, width)` view.
        ///
        /// # Errors
        /// [`RgbdError::BufferLength`] when `data` does not hold
        /// `width × height` values (the fields are public).
        pub fn view(&self) -> Result<ArrayView2<'_, u8>> {
            check_len("gray image", self.width, self.height, self.data.len())?;
            Ok(view2(self.width, self.height, &self.data))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moves_keep_the_pixel_buffer() {
        let rgb = RgbImage::from_vec(2, 1, vec![1, 2, 3, 4, 5, 6]).unwrap();
        let ptr = rgb.as_raw().as_ptr();
        let theirs: image::RgbImage = rgb.into();
        assert_eq!(theirs.get_pixel(1, 0).0, [4, 5, 6]);
        assert_eq!(theirs.as_raw().as_ptr(), ptr, "no copy");
        let ours = RgbImage::from(theirs);
        assert_eq!(ours.as_raw().as_ptr(), ptr, "no copy");

        let depth = DepthImage::from_fn(3, 2, |x, y| (x + 3 * y) as f32 * 0.1);
        let moved = depth.clone();
        let ptr = moved.as_slice().as_ptr();
        let buffer = DepthBuffer::from(moved);
        assert_eq!(buffer.get_pixel(2, 1).0, [0.5]);
        let back = DepthImage::try_from(buffer).unwrap();
        assert_eq!(back, depth);
        assert_eq!(back.as_slice().as_ptr(), ptr, "no copy");
    }

    #[test]
    fn invalid_values_and_lengths_are_refused() {
        let nan = DepthBuffer::from_fn(2, 2, |x, y| Luma([if (x, y) == (1, 1) { f32::NAN } else { 1.0 }]));
        assert!(matches!(DepthImage::try_from(nan), Err(RgbdError::InvalidDepth { x: 1, y: 1, .. })));
        let short = GrayImage { width: 3, height: 3, data: vec![0; 8] };
        assert!(matches!(image::GrayImage::try_from(short), Err(RgbdError::BufferLength { .. })));
        let far = DepthImage::from_fn(2, 1, |x, _| if x == 1 { 70.0 } else { 1.0 });
        assert!(matches!(
            far.to_luma16(DepthEncoding::MILLIMETRES),
            Err(RgbdError::DepthOutOfRange { x: 1, y: 0, .. })
        ));
        assert!(
            DepthImage::from_luma16(&Luma16Buffer::new(1, 1), DepthEncoding::Scaled { metres_per_unit: -1.0 }).is_err()
        );
    }

    #[test]
    fn apc_encoding_through_luma16_matches_the_toolbox() {
        // 0.8123 m = 8123 tenth-millimetres, stored rotated left by 3.
        let d = DepthImage::from_fn(1, 1, |_, _| 0.8123);
        let raw = d.to_luma16(DepthEncoding::Apc2016BitRotated).unwrap();
        assert_eq!(raw.get_pixel(0, 0).0, [8123u16.rotate_left(3)]);
        assert_eq!(DepthImage::from_luma16(&raw, DepthEncoding::Apc2016BitRotated).unwrap(), d);
    }

    #[test]
    fn class_maps_round_trip() {
        let map = ClassMap::new(2, 2, vec![0, 3, 65535, 1]).unwrap();
        let buffer = Luma16Buffer::from(map.clone());
        assert_eq!(buffer.get_pixel(0, 1).0, [65535]);
        assert_eq!(ClassMap::from(buffer), map);
    }

    #[cfg(feature = "ndarray")]
    #[test]
    fn views_index_rows_then_columns() {
        let rgb = RgbImage::from_vec(2, 1, vec![1, 2, 3, 4, 5, 6]).unwrap();
        assert_eq!(rgb.view()[[0, 1, 2]], 6);
        let d = DepthImage::from_fn(3, 2, |x, y| (x + 3 * y) as f32);
        assert_eq!(d.view()[[1, 0]], 3.0);
        // A transposed (column-major) array converts in logical order.
        let t = d.view().reversed_axes();
        let dt = DepthImage::from_array(t).unwrap();
        assert_eq!((dt.width(), dt.height()), (2, 3));
        assert_eq!(dt.get(1, 0), d.get(0, 1));
        let bad = ndarray::Array2::from_elem((1, 1), -1.0f32);
        assert!(DepthImage::from_array(bad.view()).is_err());
        assert!(GrayImage { width: 2, height: 2, data: vec![0; 3] }.view().is_err());
    }
}
