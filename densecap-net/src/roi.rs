//! Bilinear RoI sampling (DenseCap's "bilinear interpolation" layer, the
//! differentiable replacement of RoI pooling; Johnson et al. 2016, §3.3).
//!
//! Each box is sampled on an `S × S` grid (`S` = [`RoiSampler::output_size`],
//! 7 as in DenseCap) at the centres of its `S × S` cells; each sample is the
//! bilinear interpolation of the four nearest feature cells. The output is
//! differentiable in the features (through a gather) and in the box
//! coordinates (through the interpolation weights), so a loss on the
//! recognition head can move both.
//!
//! Coordinates: boxes are in input pixels (see [`crate::boxes`]); feature
//! cell `(j, i)` of a stride-`s` map is centred on input pixel
//! `((j + ½)·s − ½, (i + ½)·s − ½)`, the same rule as the anchors. Samples
//! outside the map are clamped to its border cells.

use burn::tensor::{Device, Int, Tensor, TensorData};

use crate::error::DetectError;

/// DenseCap's RoI output size.
pub const DENSECAP_ROI_SIZE: usize = 7;

/// Samples a fixed-size grid of features inside each box.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RoiSampler {
    /// Samples per side (7 in DenseCap).
    pub output_size: usize,
    /// Stride of the feature map in input pixels.
    pub stride: usize,
}

impl RoiSampler {
    /// Samples `boxes` (`[r, 4]` as `x0, y0, x1, y1` input pixels) from
    /// `features` (`[1, c, h, w]`), giving `[r, S·S, c]` (sample index
    /// `row · S + column`).
    ///
    /// # Errors
    /// [`DetectError::InvalidInput`] for a batch other than 1, an empty map,
    /// no boxes, or non-finite box coordinates.
    pub fn forward(&self, features: Tensor<4>, boxes: Tensor<2>) -> Result<Tensor<3>, DetectError> {
        let [n, c, h, w] = features.dims();
        let [r, four] = boxes.dims();
        if n != 1 || c == 0 || h == 0 || w == 0 {
            return Err(DetectError::InvalidInput(format!(
                "RoI features must be [1, c≥1, h≥1, w≥1], got {:?}",
                [n, c, h, w]
            )));
        }
        if r == 0 || four != 4 {
            return Err(DetectError::InvalidInput(format!("RoI boxes must be [r≥1, 4], got [{r}, {four}]")));
        }
        let s = self.output_size.max(1);
        let device = features.device();
        // [h·w, c]: one row per feature cell, gathered per sample corner.
        let table = features.reshape([c, h * w]).transpose();
        // Sample positions in feature-cell units, clamped to the map: [r, s].
        let fx = self.sample_coords(&boxes, 0, w, s, &device);
        let fy = self.sample_coords(&boxes, 1, h, s, &device);
        let fx_host = to_host(&fx)?;
        let fy_host = to_host(&fy)?;
        if fx_host.iter().chain(&fy_host).any(|v| !v.is_finite()) {
            return Err(DetectError::InvalidInput("RoI boxes have non-finite coordinates".into()));
        }
        let floor = |v: f32, len: usize| (v.floor() as usize).min(len.saturating_sub(2));
        let x0: Vec<usize> = fx_host.iter().map(|&v| floor(v, w)).collect();
        let y0: Vec<usize> = fy_host.iter().map(|&v| floor(v, h)).collect();
        let (dx, dy) = (usize::from(w > 1), usize::from(h > 1));
        // Corner indices in [r, s(y), s(x), 4] order.
        let mut idx = Vec::with_capacity(r * s * s * 4);
        for b in 0..r {
            for iy in 0..s {
                let yy = y0[b * s + iy];
                for ix in 0..s {
                    let xx = x0[b * s + ix];
                    for (oy, ox) in [(0, 0), (0, dx), (dy, 0), (dy, dx)] {
                        idx.push(((yy + oy) * w + xx + ox) as i64);
                    }
                }
            }
        }
        let idx = Tensor::<1, Int>::from_data(TensorData::new(idx, [r * s * s * 4]), &device);
        let corners = table.select(0, idx).reshape([r, s, s, 4, c]);
        // Interpolation weights from the (differentiable) positions: [r, s].
        let base = |v: Vec<usize>| {
            let f: Vec<f32> = v.into_iter().map(|i| i as f32).collect();
            Tensor::<2>::from_data(TensorData::new(f, [r, s]), &device)
        };
        let wx = (fx - base(x0)).reshape([r, 1, s, 1]); // [r, 1, s, 1]
        let wy = (fy - base(y0)).reshape([r, s, 1, 1]); // [r, s, 1, 1]
        let (ux, uy) = (wx.clone().neg().add_scalar(1.0), wy.clone().neg().add_scalar(1.0));
        let weights = Tensor::cat(vec![uy.clone() * ux.clone(), uy * wx.clone(), wy.clone() * ux, wy * wx], 3); // [r, s, s, 4]
        let out = (corners * weights.unsqueeze_dim::<5>(4)).sum_dim(3); // [r, s, s, 1, c]
        Ok(out.reshape([r, s * s, c]))
    }

    /// Sample positions along one axis (`axis` 0: x from columns 0, 2;
    /// 1: y from columns 1, 3) in feature-cell units, clamped to `[0, len − 1]`: `[r, s]`.
    fn sample_coords(&self, boxes: &Tensor<2>, axis: usize, len: usize, s: usize, device: &Device) -> Tensor<2> {
        let r = boxes.dims()[0];
        let lo = boxes.clone().slice([0..r, axis..axis + 1]); // [r, 1]
        let hi = boxes.clone().slice([0..r, axis + 2..axis + 3]); // [r, 1]
        let t: Vec<f32> = (0..s).map(|i| (i as f32 + 0.5) / s as f32).collect();
        let t = Tensor::<2>::from_data(TensorData::new(t, [1, s]), device);
        let pos = lo.clone() + (hi - lo) * t; // [r, s] input pixels
        let stride = self.stride.max(1) as f32;
        pos.add_scalar(0.5).div_scalar(stride).sub_scalar(0.5).clamp(0.0, (len - 1) as f32)
    }
}

/// A float tensor's values on the host.
pub(crate) fn to_host<const D: usize>(t: &Tensor<D>) -> Result<Vec<f32>, DetectError> {
    t.to_data().try_to_vec::<f32>().map_err(|e| DetectError::InvalidInput(format!("tensor readback: {e:?}")))
}
