//! Per-pixel class scores ([`ClassScores`]) and their arg-max labels,
//! uninformed or informed (only the classes known to be in the container).

use rayon::prelude::*;
use rgbd_fusion::ClassMap;

use crate::config::Upsample;
use crate::error::SegError;

/// For each of `n_out` output samples (pixel centres aligned with `n_src`
/// source samples, the half-pixel mapping of burn's `interpolate` without
/// `align_corners`): the two source samples around it and the weight of
/// the second, clamped at the borders.
fn bilinear_taps(n_out: usize, n_src: usize) -> Vec<(usize, usize, f32)> {
    let scale = n_src as f32 / n_out as f32;
    (0..n_out)
        .map(|i| {
            let f = ((i as f32 + 0.5) * scale - 0.5).clamp(0.0, (n_src - 1) as f32);
            let i0 = f as usize;
            (i0, (i0 + 1).min(n_src - 1), f - i0 as f32)
        })
        .collect()
}

/// Nearest source sample of each output sample (burn's nearest mapping: `⌊i · n_src / n_out⌋`).
fn nearest_taps(n_out: usize, n_src: usize) -> Vec<(usize, usize, f32)> {
    (0..n_out).map(|i| ((i * n_src / n_out).min(n_src - 1), 0, 0.0)).collect()
}

/// Per-pixel scores of background and every object class, plane-major:
/// plane 0 is background, plane `k ≥ 1` the 1-based class `k` (the
/// [`ClassMap`] convention), each plane row-major `width × height`.
///
/// The segmenter's output is a distribution per pixel; after
/// [`crate::combine`] the planes are scores (not normalised), which only
/// the arg-max reads.
#[derive(Debug, Clone, PartialEq)]
pub struct ClassScores {
    width: u32,
    height: u32,
    planes: usize,
    data: Vec<f32>,
}

impl ClassScores {
    /// Wraps `planes · width · height` values (plane-major).
    ///
    /// # Errors
    /// [`SegError::InvalidInput`] for a wrong length, fewer than two planes
    /// or a non-finite value.
    pub fn new(width: u32, height: u32, planes: usize, data: Vec<f32>) -> Result<Self, SegError> {
        let expected = planes * width as usize * height as usize;
        if planes < 2 || data.len() != expected {
            return Err(SegError::InvalidInput(format!(
                "class scores: {planes} planes of {width}×{height} need {expected} values (≥ 2 planes), got {}",
                data.len()
            )));
        }
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            return Err(SegError::InvalidInput(format!("class scores: value {} at index {i}", data[i])));
        }
        Ok(Self { width, height, planes, data })
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Planes: background + object classes.
    pub fn planes(&self) -> usize {
        self.planes
    }

    /// Object classes (planes − 1).
    pub fn classes(&self) -> usize {
        self.planes - 1
    }

    /// Plane `k` (0 = background), row-major.
    pub fn plane(&self, k: usize) -> &[f32] {
        let n = self.width as usize * self.height as usize;
        &self.data[k * n..(k + 1) * n]
    }

    /// Plane `k`, mutable.
    pub(crate) fn plane_mut(&mut self, k: usize) -> &mut [f32] {
        let n = self.width as usize * self.height as usize;
        &mut self.data[k * n..(k + 1) * n]
    }

    /// The scores a perfect net with a `grid_w × grid_h` output would give
    /// for `labels`: per grid cell, each class's share of the label pixels
    /// falling in it (pixel `(x, y)` in cell `(⌊x · grid_w / w⌋, ⌊y ·
    /// grid_h / h⌋)`). Resized back to the labels' size and arg-maxed, it
    /// is the resolution ceiling of a segmenter at that output stride: the
    /// pixel F1 no training can pass (`examples/resolution_ceiling.rs`).
    ///
    /// # Errors
    /// [`SegError::InvalidInput`] for an empty grid or one finer than the
    /// labels, a label value of `planes` or more, or fewer than two planes.
    pub fn pooled(labels: &ClassMap, planes: usize, grid_w: u32, grid_h: u32) -> Result<Self, SegError> {
        let (w, h) = (labels.width() as usize, labels.height() as usize);
        let (gw, gh) = (grid_w as usize, grid_h as usize);
        if gw == 0 || gh == 0 || gw > w || gh > h {
            return Err(SegError::InvalidInput(format!("a {gw}×{gh} grid on {w}×{h} labels")));
        }
        if let Some(&v) = labels.as_slice().iter().find(|&&v| v as usize >= planes) {
            return Err(SegError::InvalidInput(format!("label {v} with {planes} planes")));
        }
        let (cols, rows): (Vec<usize>, Vec<usize>) =
            ((0..w).map(|x| x * gw / w).collect(), (0..h).map(|y| y * gh / h).collect());
        let mut data = vec![0f32; planes * gw * gh];
        let mut area = vec![0f32; gw * gh];
        for (y, row) in labels.as_slice().chunks(w).enumerate() {
            for (x, &v) in row.iter().enumerate() {
                let cell = rows[y] * gw + cols[x];
                data[v as usize * gw * gh + cell] += 1.0;
                area[cell] += 1.0;
            }
        }
        for plane in data.chunks_mut(gw * gh) {
            plane.iter_mut().zip(&area).for_each(|(d, a)| *d /= a);
        }
        Self::new(grid_w, grid_h, planes, data)
    }

    /// Plane-major values.
    pub fn as_slice(&self) -> &[f32] {
        &self.data
    }

    /// Resampled to `width × height` (pixel centres aligned). Bilinear
    /// resampling of a distribution is still a distribution per pixel.
    pub fn resized(&self, width: u32, height: u32, mode: Upsample) -> Self {
        let (sw, sh) = (self.width as usize, self.height as usize);
        let (w, h) = (width as usize, height as usize);
        if (sw, sh) == (w, h) || w == 0 || h == 0 || sw == 0 || sh == 0 {
            return self.clone();
        }
        let taps = match mode {
            Upsample::Bilinear => bilinear_taps,
            Upsample::Nearest => nearest_taps,
        };
        let (cols, rows) = (taps(w, sw), taps(h, sh));
        let mut data = vec![0f32; self.planes * w * h];
        data.par_chunks_mut(w).enumerate().for_each(|(r, row)| {
            let (k, y) = (r / h, r % h);
            let src = &self.data[k * sw * sh..(k + 1) * sw * sh];
            let (y0, y1, ty) = rows[y];
            let (r0, r1) = (&src[y0 * sw..(y0 + 1) * sw], &src[y1 * sw..(y1 + 1) * sw]);
            for (o, &(x0, x1, tx)) in row.iter_mut().zip(&cols) {
                *o = match mode {
                    Upsample::Nearest => r0[x0],
                    Upsample::Bilinear => {
                        let top = r0[x0] + (r0[x1] - r0[x0]) * tx;
                        let bot = r1[x0] + (r1[x1] - r1[x0]) * tx;
                        top + (bot - top) * ty
                    }
                };
            }
        });
        Self { width, height, planes: self.planes, data }
    }

    /// The arg-max class per pixel. With `known` (0-based object classes,
    /// the informed setting) only background and those classes compete.
    /// Ties go to the lower class value.
    ///
    /// # Errors
    /// [`SegError::UnknownClass`] for a known class outside the planes.
    pub fn labels(&self, known: Option<&[usize]>) -> Result<ClassMap, SegError> {
        let allowed: Vec<usize> = match known {
            None => (0..self.planes).collect(),
            Some(k) => {
                if let Some((index, &class)) = k.iter().enumerate().find(|(_, c)| **c >= self.classes()) {
                    return Err(SegError::UnknownClass { index, class, classes: self.classes() });
                }
                std::iter::once(0).chain(k.iter().map(|c| c + 1)).collect()
            }
        };
        let n = self.width as usize * self.height as usize;
        let data = (0..n)
            .map(|i| {
                let mut best = (allowed[0], self.data[allowed[0] * n + i]);
                for &k in &allowed[1..] {
                    let v = self.data[k * n + i];
                    if v > best.1 || (v == best.1 && k < best.0) {
                        best = (k, v);
                    }
                }
                best.0 as u16
            })
            .collect();
        Ok(ClassMap::new(self.width, self.height, data)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resizing_matches_the_half_pixel_mapping_and_keeps_distributions() {
        // 2 × 1 → 4 × 1: centres at −0.25, 0.25, 0.75, 1.25 source pixels.
        let s = ClassScores::new(2, 1, 2, vec![0.0, 1.0, 1.0, 0.0]).unwrap();
        let b = s.resized(4, 1, Upsample::Bilinear);
        assert_eq!(b.plane(0), &[0.0, 0.25, 0.75, 1.0]);
        assert!(b.plane(0).iter().zip(b.plane(1)).all(|(a, c)| (a + c - 1.0).abs() < 1e-6));
        let n = s.resized(4, 2, Upsample::Nearest);
        assert_eq!(n.plane(1), &[1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0]);
    }

    #[test]
    fn pooled_labels_are_each_cells_class_shares() {
        // 4 × 2 labels on a 2 × 1 grid: left cell 3 × class 1 + 1 × background, right cell all class 2.
        let labels = ClassMap::new(4, 2, vec![1, 1, 2, 2, 1, 0, 2, 2]).unwrap();
        let s = ClassScores::pooled(&labels, 3, 2, 1).unwrap();
        assert_eq!((s.width(), s.height()), (2, 1));
        assert_eq!(s.as_slice(), &[0.25, 0.0, 0.75, 0.0, 0.0, 1.0]);
        // On the full grid it gives the labels back.
        assert_eq!(ClassScores::pooled(&labels, 3, 4, 2).unwrap().labels(None).unwrap(), labels);
        assert!(ClassScores::pooled(&labels, 2, 2, 1).is_err(), "label 2 needs 3 planes");
        assert!(ClassScores::pooled(&labels, 3, 0, 1).is_err());
        assert!(ClassScores::pooled(&labels, 3, 8, 1).is_err());
    }

    #[test]
    fn informed_labels_drop_absent_classes() {
        // 2 pixels, background + 2 classes.
        let s = ClassScores::new(2, 1, 3, vec![0.2, 0.5, 0.3, 0.1, 0.5, 0.4]).unwrap();
        assert_eq!(s.labels(None).unwrap().as_slice(), &[2, 0]);
        assert_eq!(s.labels(Some(&[0])).unwrap().as_slice(), &[1, 0]);
        assert!(matches!(s.labels(Some(&[2])), Err(SegError::UnknownClass { class: 2, .. })));
        assert!(ClassScores::new(2, 1, 3, vec![0.0; 5]).is_err());
        assert!(ClassScores::new(1, 1, 2, vec![0.0, f32::NAN]).is_err());
    }
}
