//! Per-pixel class scores ([`ClassScores`]) and their arg-max labels,
//! uninformed or informed (only the classes known to be in the container).

use rgbd_fusion::ClassMap;

use crate::error::SegError;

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

    /// Plane-major values.
    pub fn as_slice(&self) -> &[f32] {
        &self.data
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
