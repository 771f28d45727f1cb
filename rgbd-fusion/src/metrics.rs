//! Depth accuracy statistics against a reference depth image.

use crate::error::Result;
use crate::image::DepthImage;

/// Accumulates absolute depth errors over one or more frames.
///
/// For each frame, only pixels valid in the **reference** count towards
/// coverage; errors are taken where both estimate and reference are valid.
///
/// ```
/// use rgbd_fusion::{DepthImage, metrics::DepthErrorAccumulator};
/// let reference = DepthImage::from_vec(2, 1, vec![1.0, 2.0])?;
/// let estimate = DepthImage::from_vec(2, 1, vec![1.01, 0.0])?;
/// let mut acc = DepthErrorAccumulator::default();
/// acc.add(&estimate, &reference)?;
/// let s = acc.finish();
/// assert_eq!(s.coverage, 0.5);
/// assert!((s.median_abs_m - 0.01).abs() < 1e-6);
/// # Ok::<(), rgbd_fusion::RgbdError>(())
/// ```
#[derive(Debug, Clone, Default)]
pub struct DepthErrorAccumulator {
    errors: Vec<f32>,
    reference_valid: usize,
    estimate_valid: usize,
}

/// Summary of [`DepthErrorAccumulator`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct DepthErrorStats {
    /// Pixels valid in the reference.
    pub reference_valid: usize,
    /// Pixels valid in the estimate (anywhere).
    pub estimate_valid: usize,
    /// Pixels valid in both.
    pub compared: usize,
    /// `compared / reference_valid` (0 when the reference is empty).
    pub coverage: f64,
    /// Mean absolute error, metres (NaN when nothing was compared).
    pub mean_abs_m: f64,
    /// Median absolute error, metres (NaN when nothing was compared).
    pub median_abs_m: f64,
    /// 90th percentile of the absolute error, metres.
    pub p90_abs_m: f64,
    /// Root mean square error, metres.
    pub rmse_m: f64,
}

impl DepthErrorAccumulator {
    /// Adds one frame.
    ///
    /// # Errors
    /// [`crate::RgbdError::SizeMismatch`] if the images differ in size.
    pub fn add(&mut self, estimate: &DepthImage, reference: &DepthImage) -> Result<()> {
        estimate.check_size(reference.width(), reference.height(), "estimate vs reference depth")?;
        for (&e, &r) in estimate.as_slice().iter().zip(reference.as_slice()) {
            self.estimate_valid += (e > 0.0) as usize;
            if r > 0.0 {
                self.reference_valid += 1;
                if e > 0.0 {
                    self.errors.push((e - r).abs());
                }
            }
        }
        Ok(())
    }

    /// Computes the statistics.
    pub fn finish(mut self) -> DepthErrorStats {
        let n = self.errors.len();
        let (mut mean, mut rmse) = (f64::NAN, f64::NAN);
        if n > 0 {
            mean = self.errors.iter().map(|&e| e as f64).sum::<f64>() / n as f64;
            rmse = (self.errors.iter().map(|&e| (e as f64).powi(2)).sum::<f64>() / n as f64).sqrt();
        }
        let median = percentile(&mut self.errors, 0.5);
        let p90 = percentile(&mut self.errors, 0.9);
        DepthErrorStats {
            reference_valid: self.reference_valid,
            estimate_valid: self.estimate_valid,
            compared: n,
            coverage: if self.reference_valid == 0 { 0.0 } else { n as f64 / self.reference_valid as f64 },
            mean_abs_m: mean,
            median_abs_m: median,
            p90_abs_m: p90,
            rmse_m: rmse,
        }
    }
}

/// The `q`-quantile of `values` by the **nearest-rank** rule (`q` in
/// `[0, 1]`; the value of rank `⌈q · n⌉`, at least the first): the one
/// percentile of the workspace (depth errors, grasp heights, benchmark
/// times). Reorders `values` (selection, `O(n)`); NaN for an empty slice;
/// NaNs sort after every number.
///
/// ```
/// let mut v = [3.0f64, 1.0, 2.0, 4.0];
/// assert_eq!(rgbd_fusion::metrics::percentile(&mut v, 0.5), 2.0);
/// let mut w = [0.5f32, 0.25];
/// assert_eq!(rgbd_fusion::metrics::percentile(&mut w, 1.0), 0.5);
/// ```
pub fn percentile<T: Copy + Into<f64>>(values: &mut [T], q: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let k = ((q.clamp(0.0, 1.0) * values.len() as f64).ceil() as usize).clamp(1, values.len()) - 1;
    let (_, v, _) = values.select_nth_unstable_by(k, |a, b| (*a).into().total_cmp(&(*b).into()));
    (*v).into()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_use_nearest_rank() {
        let mut v: Vec<f32> = (1..=10).map(|i| i as f32).collect();
        assert_eq!(percentile(&mut v, 0.5), 5.0);
        assert_eq!(percentile(&mut v, 0.9), 9.0);
        assert_eq!(percentile(&mut v, 1.0), 10.0);
        assert_eq!(percentile(&mut v, 0.0), 1.0);
        assert!(percentile::<f32>(&mut [], 0.5).is_nan());
    }

    #[test]
    fn size_mismatch_is_an_error() {
        let mut acc = DepthErrorAccumulator::default();
        assert!(acc.add(&DepthImage::zeros(2, 2), &DepthImage::zeros(2, 3)).is_err());
        let s = acc.finish();
        assert_eq!(s.coverage, 0.0);
        assert!(s.median_abs_m.is_nan());
    }
}
