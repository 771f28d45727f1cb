//! A plain single-channel `f32` image.

use crate::error::{Result, UpsampleError};

/// A row-major single-channel `f32` image (depth, weights, guide
/// intensity). This crate takes plain buffers so that it depends on no
/// image library: wrap your data with [`Plane::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct Plane {
    width: usize,
    height: usize,
    data: Vec<f32>,
}

impl Plane {
    /// Wraps a row-major buffer.
    ///
    /// # Errors
    /// [`UpsampleError::BufferLength`] on a size mismatch (NaN values are
    /// checked by the algorithms that consume the plane, which name the
    /// input in the error).
    pub fn new(width: usize, height: usize, data: Vec<f32>) -> Result<Self> {
        if data.len() != width * height || width == 0 || height == 0 {
            return Err(UpsampleError::BufferLength { what: "plane", width, height, found: data.len() });
        }
        Ok(Plane { width, height, data })
    }

    /// A plane filled with `value`.
    pub fn filled(width: usize, height: usize, value: f32) -> Self {
        Plane { width, height, data: vec![value; width * height] }
    }

    /// A plane from a function of `(x, y)`.
    pub fn from_fn(width: usize, height: usize, mut f: impl FnMut(usize, usize) -> f32) -> Self {
        let mut data = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                data.push(f(x, y));
            }
        }
        Plane { width, height, data }
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }
    /// `(width, height)`.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }
    /// The values, row-major.
    pub fn as_slice(&self) -> &[f32] {
        &self.data
    }
    /// Mutable values, row-major.
    pub fn as_mut_slice(&mut self) -> &mut [f32] {
        &mut self.data
    }
    /// Consumes the plane.
    pub fn into_vec(self) -> Vec<f32> {
        self.data
    }
    /// Value at `(x, y)` (panics out of bounds, like slice indexing).
    pub fn at(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x]
    }

    pub(crate) fn check_finite(&self, what: &'static str) -> Result<()> {
        match self.data.iter().position(|v| !v.is_finite()) {
            Some(i) => Err(UpsampleError::NonFinite { what, x: i % self.width, y: i / self.width }),
            None => Ok(()),
        }
    }

    pub(crate) fn check_size(&self, what: &'static str, size: (usize, usize)) -> Result<()> {
        if self.size() != size {
            return Err(UpsampleError::SizeMismatch { what, expected: size, found: self.size() });
        }
        Ok(())
    }
}

/// Root mean square difference of two planes of the same size.
///
/// # Errors
/// [`UpsampleError::SizeMismatch`].
pub fn rmse(a: &Plane, b: &Plane) -> Result<f64> {
    b.check_size("rmse operand", a.size())?;
    let s: f64 = a.data.iter().zip(&b.data).map(|(x, y)| ((x - y) as f64).powi(2)).sum();
    Ok((s / a.data.len() as f64).sqrt())
}
