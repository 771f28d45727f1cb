//! Image-guided anisotropic TGV-L2 (Ferstl et al., ICCV 2013).
//!
//! Minimises over the depth `u` and the auxiliary field `v`
//!
//! `E(u, v) = α1 Σ |T^½ (∇u − v)| + α0 Σ |ε(v)| + Σ λ w (u − D)²`
//!
//! with the guide tensor `T^½ = exp(−β|∇I|^γ) n nᵀ + n⊥ n⊥ᵀ`, forward
//! differences with Neumann boundaries, `ε(v) = (∂x v1, ∂y v2, ∂y v1, ∂x v2)`,
//! by the first-order primal–dual method with the diagonal preconditioning
//! of Ferstl's released code (`η_p = 3`, `η_q = 2`,
//! `η_u = α1²(a² + b² + 2c² + (a+c)² + (b+c)²)`,
//! `η_v1 = α1²(b² + c²) + 4α0²`, `η_v2 = α1²(a² + c²) + 4α0²`), the step
//! update `μ = 1/√(1 + 0.7 τ λ)` (τ ← μτ, σ ← σ/μ while σ < 1000) and
//! over-relaxation of `u` and `v` by `μ`. Depth is normalised to `[0, 1]`
//! over the data before solving and mapped back afterwards.
//!
//! Beyond the reference: the iteration starts from a coarse-to-fine
//! solution (the same problem solved on a 2× pyramid, each level
//! initialised from the one below through a joint-bilateral 2× upsampling
//! on the guide, [`TgvParams::level_guide_sigma`]; the coarsest from a
//! push-pull fill) instead of from the sparse data, so far fewer
//! full-resolution iterations reach the same energy. By default `u` is
//! kept within the range of the data ([`TgvParams::clamp_to_data_range`]),
//! a box constraint the reference does not have. Colour guides
//! ([`tgv_upsample_multichannel`]) steer the tensor through the colour
//! structure tensor. [`TgvReport::energy`] is `E(u, v)`
//! above, evaluated on the normalised depth.
//!
//! Implementation: `f32` structure-of-arrays buffers allocated once per
//! level, one fused sweep for the dual update + projections and one for the
//! primal update + data prox + over-relaxation, rows split across threads
//! with rayon.

use crate::error::{Result, UpsampleError};
use crate::init::push_pull_fill;
use crate::plane::Plane;
use crate::solver::Solver;

/// TGV parameters. Defaults are the released code's (on depth normalised
/// to `[0, 1]`), with the edge weight that code actually used.
#[derive(Debug, Clone, PartialEq)]
pub struct TgvParams {
    /// Weight of the second-order term.
    pub alpha0: f32,
    /// Weight of the first-order term.
    pub alpha1: f32,
    /// Data weight λ (multiplies the per-pixel weight mask).
    pub lambda: f32,
    /// Edge weight `exp(−β |∇I|^γ)`: β.
    pub beta: f32,
    /// Edge weight exponent γ.
    pub gamma: f32,
    /// Maximum full-resolution iterations.
    pub max_iterations: usize,
    /// Stop when the mean absolute change of `u` per iteration (normalised
    /// depth) falls below this.
    pub tolerance: f32,
    /// Iterations run before the tolerance is checked (the dual variables
    /// start at zero, so `u` moves little in the first iterations).
    pub min_iterations: usize,
    /// Coarse-to-fine levels below full resolution (0 = start at full
    /// resolution from the push-pull fill; the released code starts from the
    /// sparse data, see [`TgvParams::sparse_start`]).
    pub pyramid_levels: usize,
    /// Iterations per coarse level.
    pub coarse_iterations: usize,
    /// Each coarse level's depth is carried to the next finer one by a
    /// joint-bilateral 2× upsampling with this range σ on the guide
    /// (guide units; summed over channels), so depth edges stay on the
    /// guide's edges; 0 = plain bilinear.
    pub level_guide_sigma: f32,
    /// Start from the sparse data (zeros where the weight is 0), as the
    /// released code does; overrides the pyramid.
    pub sparse_start: bool,
    /// Evaluate the energy every this many iterations (0 = only at the end).
    pub energy_every: usize,
    /// The released code's step update `μ = 1/√(1 + 0.7 τ λ)` (τ ← μτ,
    /// σ ← σ/μ while σ < 1000, over-relaxation μ). It assumes the data term
    /// is strongly convex everywhere, which sparse data is not, and then
    /// shrinks the primal step until `v` barely moves; `false` keeps
    /// `τ = σ = 1` with over-relaxation 1 (plain preconditioned
    /// primal–dual, which converges for any weights).
    pub step_update: bool,
    /// Keep the depth within the range of the known data (`[min, max]` of
    /// the depth where the weight is positive): the box constraint is
    /// projected on in every primal step, so the result is the minimiser of
    /// `E` over depths in that range. TGV's second-order term extrapolates
    /// slopes into holes; next to steep, noisy data that can overshoot far
    /// beyond anything measured (negative depth, seen on random input), and
    /// a depth outside the measured range cannot be checked against
    /// anything. `false` is Ferstl's unconstrained problem, for
    /// extrapolating a surface beyond the nearest or farthest measurement.
    pub clamp_to_data_range: bool,
}

impl Default for TgvParams {
    fn default() -> Self {
        TgvParams {
            alpha0: 17.0,
            alpha1: 1.2,
            lambda: 40.0,
            beta: 10.0,
            gamma: 0.75,
            max_iterations: 1000,
            tolerance: 2e-5,
            min_iterations: 20,
            pyramid_levels: 3,
            coarse_iterations: 100,
            level_guide_sigma: 0.02,
            sparse_start: false,
            energy_every: 0,
            step_update: true,
            clamp_to_data_range: true,
        }
    }
}

impl TgvParams {
    /// The edge weight the released code intended (β = 9, γ = 0.85); a typo
    /// made it always use β = 10, γ = 0.75 (the default here).
    pub fn intended_edge_weight(mut self) -> Self {
        self.beta = 9.0;
        self.gamma = 0.85;
        self
    }

    /// Settings for regular-grid upsampling by `factor` (one sample per
    /// `factor × factor` pixels): the defaults up to ×4, and from ×8 on the
    /// sparse-data tuning: α1 = 0.2 (point data are cheap to ignore for the
    /// first-order term, so it must be weaker), a sharper edge weight
    /// (β = 10 · 2^0.75 ≈ 16.8, i.e. the guide's contrast doubled) and two
    /// pyramid levels, at most 150 full-resolution iterations (the weak
    /// first-order term makes the tolerance stop late; RMSE changes < 1 %
    /// after 150). Tuned on the noisy Middlebury benchmark of Park et
    /// al. (art, books, moebius; see the crate README for the figures).
    pub fn for_grid_factor(factor: usize) -> Self {
        if factor < 8 {
            return TgvParams::default();
        }
        TgvParams {
            alpha1: 0.2,
            beta: 10.0 * 2f32.powf(0.75),
            pyramid_levels: 2,
            max_iterations: 150,
            ..TgvParams::default()
        }
    }

    fn check(&self) -> Result<()> {
        let pos = [("alpha0", self.alpha0), ("alpha1", self.alpha1), ("lambda", self.lambda)];
        for (n, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(UpsampleError::InvalidParameter(format!("{n} must be finite and positive, got {v}")));
            }
        }
        for (n, v) in [
            ("beta", self.beta),
            ("gamma", self.gamma),
            ("tolerance", self.tolerance),
            ("level_guide_sigma", self.level_guide_sigma),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(UpsampleError::InvalidParameter(format!("{n} must be finite and >= 0, got {v}")));
            }
        }
        Ok(())
    }
}

/// Diagnostics of a TGV solve.
#[derive(Debug, Clone, PartialEq)]
pub struct TgvReport {
    /// Full-resolution iterations run.
    pub iterations: usize,
    /// Iterations on the coarse levels (all levels together).
    pub coarse_iterations: usize,
    /// Final mean absolute change of `u` per iteration (normalised depth).
    pub last_change: f32,
    /// Final energy `E(u, v)` on the normalised depth.
    pub energy: f64,
    /// Energies at every `energy_every` iterations: `(iteration, E)`.
    pub energy_trace: Vec<(usize, f64)>,
}

/// Fills the holes of a depth image: [`tgv_upsample`] with weight 1 where
/// `depth` holds a positive finite value and 0 elsewhere (missing depth is
/// 0, as in `rgbd_fusion::DepthImage`), guided by `guide` (e.g. the colour
/// image's luma in `[0, 1]`).
///
/// # Errors
/// As [`tgv_upsample`] ([`UpsampleError::NoData`] for a depth image without
/// any measurement).
///
/// ```
/// use tgv_upsample::{fill_missing, Plane, TgvParams};
/// let depth = Plane::from_fn(16, 12, |x, y| if (6..9).contains(&x) && (4..7).contains(&y) { 0.0 } else { 0.8 });
/// let (filled, _) = fill_missing(&depth, &Plane::filled(16, 12, 0.5), &TgvParams::default())?;
/// assert!((filled.at(7, 5) - 0.8).abs() < 1e-3);
/// # Ok::<(), tgv_upsample::UpsampleError>(())
/// ```
pub fn fill_missing(depth: &Plane, guide: &Plane, params: &TgvParams) -> Result<(Plane, TgvReport)> {
    let (w, h) = depth.size();
    let weight = Plane::from_fn(w, h, |x, y| {
        let d = depth.at(x, y);
        if d.is_finite() && d > 0.0 { 1.0 } else { 0.0 }
    });
    let data = Plane::from_fn(w, h, |x, y| {
        let d = depth.at(x, y);
        if d.is_finite() { d } else { 0.0 }
    });
    tgv_upsample(&data, &weight, guide, params)
}

/// TGV upsampling / inpainting of `data` guided by `guide`.
///
/// `weight` is the per-pixel data confidence (0 = no data; any
/// non-negative real value, no regular grid needed), `data` the depth where
/// the weight is positive (ignored elsewhere), `guide` the intensity image
/// (e.g. grey values in `[0, 1]`). All three have the output size.
///
/// # Errors
/// [`UpsampleError::SizeMismatch`], [`UpsampleError::NonFinite`] (in data
/// where weighted, the weights or the guide), [`UpsampleError::NegativeWeight`],
/// [`UpsampleError::NoData`] for all-zero weights,
/// [`UpsampleError::InvalidParameter`].
///
/// ```
/// use tgv_upsample::{tgv_upsample, Plane, TgvParams};
/// // A tilted plane known at every 4th pixel.
/// let (w, h) = (48, 32);
/// let truth = Plane::from_fn(w, h, |x, y| 1.0 + 0.01 * x as f32 + 0.02 * y as f32);
/// let weight = Plane::from_fn(w, h, |x, y| if x % 4 == 1 && y % 4 == 1 { 1.0 } else { 0.0 });
/// let guide = Plane::filled(w, h, 0.5);
/// let (depth, report) = tgv_upsample(&truth, &weight, &guide, &TgvParams::default())?;
/// assert!((depth.at(20, 20) - truth.at(20, 20)).abs() < 1e-3);
/// assert!(report.iterations > 0);
/// # Ok::<(), tgv_upsample::UpsampleError>(())
/// ```
pub fn tgv_upsample(data: &Plane, weight: &Plane, guide: &Plane, params: &TgvParams) -> Result<(Plane, TgvReport)> {
    tgv_upsample_multichannel(data, weight, std::slice::from_ref(guide), params)
}

/// [`tgv_upsample`] guided by a multi-channel image (e.g. the R, G, B
/// planes of the colour image, each in `[0, 1]`).
///
/// The edge direction `n` and strength `|∇I|` come from the colour
/// structure tensor `Σ_c ∇I_c ∇I_cᵀ` (Di Zenzo): `n` is its dominant
/// eigenvector and `|∇I|` the square root of its largest eigenvalue, so an
/// edge between two colours of equal brightness still steers the
/// regulariser. With one channel this is exactly [`tgv_upsample`].
///
/// # Errors
/// As [`tgv_upsample`], plus [`UpsampleError::InvalidParameter`] for an
/// empty channel list.
pub fn tgv_upsample_multichannel(
    data: &Plane,
    weight: &Plane,
    guide: &[Plane],
    params: &TgvParams,
) -> Result<(Plane, TgvReport)> {
    params.check()?;
    let size = data.size();
    weight.check_size("weight vs data", size)?;
    if guide.is_empty() {
        return Err(UpsampleError::InvalidParameter("the guide needs at least one channel".into()));
    }
    for g in guide {
        g.check_size("guide vs data", size)?;
        g.check_finite("guide")?;
    }
    weight.check_finite("weight")?;
    let (w, _) = size;
    let mut lo = f32::INFINITY;
    let mut hi = f32::NEG_INFINITY;
    for (i, (&d, &k)) in data.as_slice().iter().zip(weight.as_slice()).enumerate() {
        if k < 0.0 {
            return Err(UpsampleError::NegativeWeight { x: i % w, y: i / w, value: k });
        }
        if k > 0.0 {
            if !d.is_finite() {
                return Err(UpsampleError::NonFinite { what: "data", x: i % w, y: i / w });
            }
            lo = lo.min(d);
            hi = hi.max(d);
        }
    }
    if !lo.is_finite() {
        return Err(UpsampleError::NoData);
    }
    let scale = if hi > lo { hi - lo } else { 1.0 };
    let norm = Plane::from_fn(size.0, size.1, |x, y| {
        let i = y * size.0 + x;
        if weight.as_slice()[i] > 0.0 { (data.as_slice()[i] - lo) / scale } else { 0.0 }
    });
    let wts = Plane::new(size.0, size.1, weight.as_slice().to_vec())?;

    // Coarse-to-fine start.
    let mut coarse_its = 0;
    let init = if params.sparse_start {
        (norm.clone(), None)
    } else {
        let mut pyramid = vec![(norm.clone(), wts.clone(), guide.to_vec())];
        for _ in 0..params.pyramid_levels {
            let (d, k, g) = pyramid.last().expect("level");
            if d.width() < 16 || d.height() < 16 {
                break;
            }
            pyramid.push(downsample_level(d, k, g));
        }
        let (d, k, _) = pyramid.last().expect("level");
        let mut u = push_pull_fill(d, k);
        let mut v = None;
        for lvl in (1..pyramid.len()).rev() {
            let (d, k, g) = &pyramid[lvl];
            // Coarser levels are cheaper: give each 4× the iterations of
            // the level above it, starting from `coarse_iterations`.
            let its = params.coarse_iterations << (2 * (lvl - 1)).min(8);
            let mut s = Solver::new(d, k, g, params, u, v);
            coarse_its += s.run(its, params.tolerance, params.min_iterations, 0).0;
            let (fw, fh) = pyramid[lvl - 1].0.size();
            let (cw, ch) = d.size();
            let coarse_u = Plane::new(cw, ch, s.u).expect("level size");
            u = if params.level_guide_sigma > 0.0 {
                upsample_guided(&coarse_u, g, &pyramid[lvl - 1].2, params.level_guide_sigma)
            } else {
                upsample_bilinear(&coarse_u, fw, fh)
            };
            // v is a per-pixel gradient: halve it on the 2× finer grid.
            let half = |f: Vec<f32>| {
                let mut p = upsample_bilinear(&Plane::new(cw, ch, f).expect("level size"), fw, fh);
                p.as_mut_slice().iter_mut().for_each(|x| *x *= 0.5);
                p
            };
            v = Some((half(s.v1), half(s.v2)));
        }
        (push_pull_blend(u, &pyramid[0].0, &pyramid[0].1), v)
    };
    let (init, v_init) = init;
    let mut solver = Solver::new(&norm, &wts, guide, params, init, v_init);
    let (iterations, last_change, trace) =
        solver.run(params.max_iterations, params.tolerance, params.min_iterations, params.energy_every);
    let energy = solver.energy();
    let mut trace = trace;
    trace.push((iterations, energy));
    let out: Vec<f32> = solver.u.iter().map(|v| v * scale + lo).collect();
    Ok((
        Plane::new(size.0, size.1, out)?,
        TgvReport { iterations, coarse_iterations: coarse_its, last_change, energy, energy_trace: trace },
    ))
}

/// Keeps the coarse estimate but snaps pixels with full weight to their data.
fn push_pull_blend(u: Plane, data: &Plane, weight: &Plane) -> Plane {
    let v = u
        .as_slice()
        .iter()
        .zip(data.as_slice().iter().zip(weight.as_slice()))
        .map(|(&c, (&d, &k))| {
            let t = k.min(1.0);
            t * d + (1.0 - t) * c
        })
        .collect();
    Plane::new(u.width(), u.height(), v).expect("same size")
}

/// One pyramid level down: weighted 2×2 average of the data, summed
/// weights (capped at 1 per sample), mean guide channels.
fn downsample_level(d: &Plane, k: &Plane, g: &[Plane]) -> (Plane, Plane, Vec<Plane>) {
    let (w, h) = d.size();
    let (nw, nh) = (w.div_ceil(2), h.div_ceil(2));
    let mut dv = vec![0.0f32; nw * nh];
    let mut kv = vec![0.0f32; nw * nh];
    for y in 0..h {
        for x in 0..w {
            let j = (y / 2) * nw + x / 2;
            let i = y * w + x;
            dv[j] += d.as_slice()[i] * k.as_slice()[i];
            kv[j] += k.as_slice()[i];
        }
    }
    for j in 0..nw * nh {
        if kv[j] > 0.0 {
            dv[j] /= kv[j];
        }
        kv[j] = kv[j].min(1.0);
    }
    (
        Plane::new(nw, nh, dv).expect("size"),
        Plane::new(nw, nh, kv).expect("size"),
        g.iter().map(downsample_mean).collect(),
    )
}

/// 2×2 mean (partial blocks at odd borders average what they hold).
fn downsample_mean(g: &Plane) -> Plane {
    let (w, h) = g.size();
    let (nw, nh) = (w.div_ceil(2), h.div_ceil(2));
    let mut gv = vec![0.0f32; nw * nh];
    let mut cnt = vec![0.0f32; nw * nh];
    for y in 0..h {
        for x in 0..w {
            let j = (y / 2) * nw + x / 2;
            gv[j] += g.as_slice()[y * w + x];
            cnt[j] += 1.0;
        }
    }
    gv.iter_mut().zip(&cnt).for_each(|(v, c)| *v /= c);
    Plane::new(nw, nh, gv).expect("size")
}

/// For each of `n_out` output samples (pixel centres aligned with `n_src`
/// source samples): the two source samples around it and the weight of the
/// second, `(i0, i1, t)`; clamped at the borders.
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

/// Joint-bilateral 2× upsampling of a coarse level: each fine pixel takes
/// the 2 × 2 coarse pixels around it with their bilinear weights times a
/// guide-similarity weight (fine guide at the pixel against the coarse
/// guide at the neighbour, range σ `sigma`), so depth edges stay where the
/// guide's are; where the guide is flat it is exactly bilinear (affine
/// depth is reproduced).
pub(crate) fn upsample_guided(coarse: &Plane, coarse_guide: &[Plane], fine_guide: &[Plane], sigma: f32) -> Plane {
    use rayon::prelude::*;
    let (cw, ch) = coarse.size();
    let (fw, fh) = fine_guide[0].size();
    let inv_r = -0.5 / (sigma * sigma);
    let (cols, rows) = (bilinear_taps(fw, cw), bilinear_taps(fh, ch));
    let mut out = vec![0.0f32; fw * fh];
    out.par_chunks_mut(fw).enumerate().for_each(|(y, row)| {
        let (y0, y1, ty) = rows[y];
        for (x, o) in row.iter_mut().enumerate() {
            let (x0, x1, tx) = cols[x];
            let taps = [
                (x0, y0, (1.0 - tx) * (1.0 - ty)),
                (x1, y0, tx * (1.0 - ty)),
                (x0, y1, (1.0 - tx) * ty),
                (x1, y1, tx * ty),
            ];
            let (mut num, mut den, mut plain) = (0.0f32, 0.0f32, 0.0f32);
            for (qx, qy, wb) in taps {
                let mut dg = 0.0f32;
                for (cg, fg) in coarse_guide.iter().zip(fine_guide) {
                    let d = cg.at(qx, qy) - fg.at(x, y);
                    dg += d * d;
                }
                let wgt = wb * (inv_r * dg).exp();
                let v = coarse.at(qx, qy);
                num += wgt * v;
                den += wgt;
                plain += wb * v;
            }
            *o = if den > 1e-12 { num / den } else { plain };
        }
    });
    Plane::new(fw, fh, out).expect("size")
}

/// Bilinear resampling to `w × h` (pixel centres aligned), rows in parallel.
pub(crate) fn upsample_bilinear(p: &Plane, w: usize, h: usize) -> Plane {
    use rayon::prelude::*;
    let (pw, ph) = p.size();
    let (cols, rows) = (bilinear_taps(w, pw), bilinear_taps(h, ph));
    let src = p.as_slice();
    let mut out = vec![0.0f32; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let (y0, y1, ty) = rows[y];
        let (r0, r1) = (&src[y0 * pw..(y0 + 1) * pw], &src[y1 * pw..(y1 + 1) * pw]);
        for (o, &(x0, x1, tx)) in row.iter_mut().zip(&cols) {
            let top = r0[x0] * (1.0 - tx) + r0[x1] * tx;
            let bot = r1[x0] * (1.0 - tx) + r1[x1] * tx;
            *o = top * (1.0 - ty) + bot * ty;
        }
    });
    Plane::new(w, h, out).expect("size")
}
