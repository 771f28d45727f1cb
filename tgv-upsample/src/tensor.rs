//! The anisotropic diffusion tensor `T^½ = w nnᵀ + n⊥n⊥ᵀ` from a guide image.

use crate::plane::Plane;

/// Per-pixel tensor components `a = T11`, `b = T22`, `c = T12`.
#[derive(Debug, Clone)]
pub(crate) struct Tensor {
    pub a: Vec<f32>,
    pub b: Vec<f32>,
    pub c: Vec<f32>,
}

/// 3 × 3 Gaussian with σ = 0.5 (normalised), replicate borders.
pub(crate) fn gaussian_3x3(p: &Plane) -> Plane {
    let g1 = (-1.0f32 / (2.0 * 0.25)).exp();
    let k = [g1, 1.0, g1];
    let norm: f32 = k.iter().sum();
    let k = k.map(|v| v / norm);
    let (w, h) = p.size();
    let src = p.as_slice();
    let mut tmp = vec![0.0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            let xm = x.saturating_sub(1);
            let xp = (x + 1).min(w - 1);
            tmp[y * w + x] = k[0] * src[y * w + xm] + k[1] * src[y * w + x] + k[2] * src[y * w + xp];
        }
    }
    Plane::from_fn(w, h, |x, y| {
        let ym = y.saturating_sub(1);
        let yp = (y + 1).min(h - 1);
        k[0] * tmp[ym * w + x] + k[1] * tmp[y * w + x] + k[2] * tmp[yp * w + x]
    })
}

/// Builds the tensor from the guide channels (any range; the exponent acts
/// on `|∇I|` as given). `beta`, `gamma`: edge weight `exp(−β |∇I|^γ)`,
/// floored at 1e-8. Forward differences; `n = (1, 0)` where `|∇I| < 1e-8`.
/// Several channels combine through the structure tensor
/// `J = Σ_c ∇I_c ∇I_cᵀ`: `|∇I|² = λ_max(J)` and `n` its eigenvector (for one
/// channel, `n = ∇I / |∇I|`).
pub(crate) fn tensor_from_guides(guides: &[Plane], beta: f32, gamma: f32) -> Tensor {
    use rayon::prelude::*;
    let smooth: Vec<Plane> = guides.iter().map(gaussian_3x3).collect();
    let (w, h) = smooth[0].size();
    let n = w * h;
    let (mut a, mut b, mut c) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    (a.par_chunks_mut(w), b.par_chunks_mut(w), c.par_chunks_mut(w)).into_par_iter().enumerate().for_each(
        |(y, (a, b, c))| {
            for x in 0..w {
                let i = y * w + x;
                let (mut jxx, mut jyy, mut jxy) = (0.0f32, 0.0f32, 0.0f32);
                let (mut gx1, mut gy1) = (0.0f32, 0.0f32);
                for g in &smooth {
                    let s = g.as_slice();
                    let gx = if x + 1 < w { s[i + 1] - s[i] } else { 0.0 };
                    let gy = if y + 1 < h { s[i + w] - s[i] } else { 0.0 };
                    jxx += gx * gx;
                    jyy += gy * gy;
                    jxy += gx * gy;
                    (gx1, gy1) = (gx, gy);
                }
                // One channel: the gradient's own direction (the eigenvector
                // below equals it only up to rounding).
                let (mag, nx, ny) = if smooth.len() == 1 {
                    let mag = (jxx + jyy).sqrt();
                    if mag < 1e-8 { (mag, 1.0, 0.0) } else { (mag, gx1 / mag, gy1 / mag) }
                } else {
                    // Largest eigenvalue and its eigenvector of [[jxx, jxy], [jxy, jyy]].
                    let half_tr = 0.5 * (jxx + jyy);
                    let disc = (0.25 * (jxx - jyy) * (jxx - jyy) + jxy * jxy).sqrt();
                    let lmax = half_tr + disc;
                    let mag = lmax.max(0.0).sqrt();
                    let (ex, ey) = if jxx >= jyy { (lmax - jyy, jxy) } else { (jxy, lmax - jxx) };
                    let en = (ex * ex + ey * ey).sqrt();
                    if mag < 1e-8 || en < 1e-20 { (mag, 1.0, 0.0) } else { (mag, ex / en, ey / en) }
                };
                let wt = if mag < 1e-8 { 1.0 } else { (-beta * mag.powf(gamma)).exp().max(1e-8) };
                // T = wt n nᵀ + n⊥ n⊥ᵀ with n⊥ = (−ny, nx).
                a[x] = wt * nx * nx + ny * ny;
                b[x] = wt * ny * ny + nx * nx;
                c[x] = (wt - 1.0) * nx * ny;
            }
        },
    );
    Tensor { a, b, c }
}
