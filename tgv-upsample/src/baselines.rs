//! Baselines for comparison tables: bicubic (regular grids) and joint
//! bilateral upsampling.

use crate::error::{Result, UpsampleError};
use crate::plane::Plane;

/// Keys cubic kernel with `a = −0.5` (Catmull–Rom; MATLAB `imresize`).
fn keys(t: f32) -> f32 {
    let t = t.abs();
    let a = -0.5;
    if t <= 1.0 {
        (a + 2.0) * t * t * t - (a + 3.0) * t * t + 1.0
    } else if t < 2.0 {
        a * t * t * t - 5.0 * a * t * t + 8.0 * a * t - 4.0 * a
    } else {
        0.0
    }
}

/// Where low-resolution sample `i` lies on the high-resolution grid for
/// integer factor `s`: `s·i + offset`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridPlacement {
    /// Upsampling factor.
    pub factor: usize,
    /// High-resolution coordinate of low-resolution sample 0.
    pub offset: f32,
}

impl GridPlacement {
    /// Ferstl's placement: low-res `(i, j)` at `(s·i + s/2 − 1, s·j + s/2 − 1)`.
    ///
    /// # Errors
    /// [`UpsampleError::InvalidParameter`] for a factor below 2.
    pub fn ferstl(factor: usize) -> Result<Self> {
        if factor < 2 {
            return Err(UpsampleError::InvalidParameter(format!("upsampling factor {factor} < 2")));
        }
        Ok(GridPlacement { factor, offset: (factor / 2) as f32 - 1.0 })
    }

    /// Pixel-area alignment (MATLAB `imresize`, OpenCV `resize`): low-res
    /// pixel `i` covers high-res pixels `s·i … s·i + s − 1`, so its centre
    /// is at `s·i + s/2 − 0.5`.
    ///
    /// # Errors
    /// [`UpsampleError::InvalidParameter`] for a factor below 2.
    pub fn pixel_centres(factor: usize) -> Result<Self> {
        if factor < 2 {
            return Err(UpsampleError::InvalidParameter(format!("upsampling factor {factor} < 2")));
        }
        Ok(GridPlacement { factor, offset: factor as f32 / 2.0 - 0.5 })
    }

    /// Scatters low-resolution samples onto the high-resolution grid:
    /// returns (data, weight) planes of `width × height` with weight 1 at
    /// the sample positions.
    pub fn scatter(&self, low: &Plane, width: usize, height: usize) -> (Plane, Plane) {
        let mut d = Plane::filled(width, height, 0.0);
        let mut k = Plane::filled(width, height, 0.0);
        for j in 0..low.height() {
            for i in 0..low.width() {
                let x = (self.factor * i) as f32 + self.offset;
                let y = (self.factor * j) as f32 + self.offset;
                let (x, y) = (x.round() as usize, y.round() as usize);
                if x < width && y < height {
                    d.as_mut_slice()[y * width + x] = low.at(i, j);
                    k.as_mut_slice()[y * width + x] = 1.0;
                }
            }
        }
        (d, k)
    }
}

/// Bicubic interpolation of a regular low-resolution grid to
/// `width × height`, with border samples replicated.
///
/// # Errors
/// [`UpsampleError::NonFinite`] for NaN input.
pub fn bicubic_upsample(low: &Plane, placement: GridPlacement, width: usize, height: usize) -> Result<Plane> {
    low.check_finite("low-resolution depth")?;
    let s = placement.factor as f32;
    let (lw, lh) = low.size();
    let weights = |pos: f32, n: usize| -> ([usize; 4], [f32; 4]) {
        let t = (pos - placement.offset) / s;
        let f = t.floor();
        let mut idx = [0usize; 4];
        let mut wt = [0.0f32; 4];
        for k in 0..4 {
            let j = f as i64 - 1 + k as i64;
            idx[k] = j.clamp(0, n as i64 - 1) as usize;
            wt[k] = keys(t - j as f32);
        }
        (idx, wt)
    };
    let cols: Vec<_> = (0..width).map(|x| weights(x as f32, lw)).collect();
    let mut out = Vec::with_capacity(width * height);
    for y in 0..height {
        let (ri, rw) = weights(y as f32, lh);
        for (ci, cw) in &cols {
            let mut acc = 0.0;
            for a in 0..4 {
                let mut row = 0.0;
                for b in 0..4 {
                    row += cw[b] * low.at(ci[b], ri[a]);
                }
                acc += rw[a] * row;
            }
            out.push(acc);
        }
    }
    Plane::new(width, height, out)
}

/// Joint bilateral upsampling (Kopf et al. 2007) of weighted sparse data:
/// `u(p) = Σ_q w(q) G_s(|p−q|) G_r(|I(p)−I(q)|) D(q) / Σ …` over a window of
/// radius `radius` px. Pixels whose window holds no data get 0 and weight 0
/// in the returned confidence plane.
///
/// # Errors
/// Size mismatch, NaN guide, or a non-positive sigma.
pub fn joint_bilateral_upsample(
    data: &Plane,
    weight: &Plane,
    guide: &Plane,
    radius: usize,
    sigma_spatial_px: f32,
    sigma_range: f32,
) -> Result<(Plane, Plane)> {
    let size = data.size();
    weight.check_size("weight vs data", size)?;
    guide.check_size("guide vs data", size)?;
    guide.check_finite("guide")?;
    if !(sigma_spatial_px > 0.0 && sigma_range > 0.0) {
        return Err(UpsampleError::InvalidParameter("bilateral sigmas must be positive".into()));
    }
    let (w, h) = size;
    let r = radius as i64;
    let inv_s = -0.5 / (sigma_spatial_px * sigma_spatial_px);
    let inv_r = -0.5 / (sigma_range * sigma_range);
    use rayon::prelude::*;
    let rows: Vec<(Vec<f32>, Vec<f32>)> = (0..h)
        .into_par_iter()
        .map(|y| {
            let mut out = vec![0.0; w];
            let mut conf = vec![0.0; w];
            for x in 0..w {
                let gp = guide.at(x, y);
                let (mut num, mut den) = (0.0f32, 0.0f32);
                for dy in -r..=r {
                    let yy = y as i64 + dy;
                    if yy < 0 || yy >= h as i64 {
                        continue;
                    }
                    for dx in -r..=r {
                        let xx = x as i64 + dx;
                        if xx < 0 || xx >= w as i64 {
                            continue;
                        }
                        let i = yy as usize * w + xx as usize;
                        let k = weight.as_slice()[i];
                        if k <= 0.0 {
                            continue;
                        }
                        let dg = guide.as_slice()[i] - gp;
                        let wt = k * (inv_s * (dx * dx + dy * dy) as f32 + inv_r * dg * dg).exp();
                        num += wt * data.as_slice()[i];
                        den += wt;
                    }
                }
                if den > 0.0 {
                    out[x] = num / den;
                    conf[x] = den;
                }
            }
            (out, conf)
        })
        .collect();
    let mut out = Vec::with_capacity(w * h);
    let mut conf = Vec::with_capacity(w * h);
    for (o, c) in rows {
        out.extend(o);
        conf.extend(c);
    }
    Ok((Plane::new(w, h, out)?, Plane::new(w, h, conf)?))
}
