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
//! initialised from the one below; the coarsest from a push-pull fill)
//! instead of from the sparse data, so far fewer full-resolution
//! iterations reach the same energy. [`TgvReport::energy`] is `E(u, v)`
//! above, evaluated on the normalised depth.
//!
//! Implementation: `f32` structure-of-arrays buffers allocated once per
//! level, one fused sweep for the dual update + projections and one for the
//! primal update + data prox + over-relaxation, rows split across threads
//! with rayon.

use rayon::prelude::*;

use crate::error::{Result, UpsampleError};
use crate::init::push_pull_fill;
use crate::plane::Plane;
use crate::tensor::{Tensor, tensor_from_guide};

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
            sparse_start: false,
            energy_every: 0,
            step_update: true,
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

    fn check(&self) -> Result<()> {
        let pos = [("alpha0", self.alpha0), ("alpha1", self.alpha1), ("lambda", self.lambda)];
        for (n, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(UpsampleError::InvalidParameter(format!("{n} must be finite and positive, got {v}")));
            }
        }
        for (n, v) in [("beta", self.beta), ("gamma", self.gamma), ("tolerance", self.tolerance)] {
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
    params.check()?;
    let size = data.size();
    weight.check_size("weight vs data", size)?;
    guide.check_size("guide vs data", size)?;
    guide.check_finite("guide")?;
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
        let mut pyramid = vec![(norm.clone(), wts.clone(), guide.clone())];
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
            u = upsample_bilinear(&Plane::new(cw, ch, s.u).expect("level size"), fw, fh);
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
/// weights (capped at 1 per sample), mean guide.
fn downsample_level(d: &Plane, k: &Plane, g: &Plane) -> (Plane, Plane, Plane) {
    let (w, h) = d.size();
    let (nw, nh) = (w.div_ceil(2), h.div_ceil(2));
    let mut dv = vec![0.0f32; nw * nh];
    let mut kv = vec![0.0f32; nw * nh];
    let mut gv = vec![0.0f32; nw * nh];
    let mut cnt = vec![0.0f32; nw * nh];
    for y in 0..h {
        for x in 0..w {
            let j = (y / 2) * nw + x / 2;
            let i = y * w + x;
            dv[j] += d.as_slice()[i] * k.as_slice()[i];
            kv[j] += k.as_slice()[i];
            gv[j] += g.as_slice()[i];
            cnt[j] += 1.0;
        }
    }
    for j in 0..nw * nh {
        if kv[j] > 0.0 {
            dv[j] /= kv[j];
        }
        gv[j] /= cnt[j];
        kv[j] = kv[j].min(1.0);
    }
    (
        Plane::new(nw, nh, dv).expect("size"),
        Plane::new(nw, nh, kv).expect("size"),
        Plane::new(nw, nh, gv).expect("size"),
    )
}

/// Bilinear resampling to `w × h` (pixel centres aligned).
pub(crate) fn upsample_bilinear(p: &Plane, w: usize, h: usize) -> Plane {
    let (pw, ph) = p.size();
    let sx = pw as f32 / w as f32;
    let sy = ph as f32 / h as f32;
    Plane::from_fn(w, h, |x, y| {
        let fx = ((x as f32 + 0.5) * sx - 0.5).clamp(0.0, (pw - 1) as f32);
        let fy = ((y as f32 + 0.5) * sy - 0.5).clamp(0.0, (ph - 1) as f32);
        let (x0, y0) = (fx.floor() as usize, fy.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(pw - 1), (y0 + 1).min(ph - 1));
        let (tx, ty) = (fx - x0 as f32, fy - y0 as f32);
        let top = p.at(x0, y0) * (1.0 - tx) + p.at(x1, y0) * tx;
        let bot = p.at(x0, y1) * (1.0 - tx) + p.at(x1, y1) * tx;
        top * (1.0 - ty) + bot * ty
    })
}

/// Solver state for one resolution (all buffers allocated once).
struct Solver {
    w: usize,
    h: usize,
    alpha0: f32,
    alpha1: f32,
    lambda: f32,
    step_update: bool,
    t: Tensor,
    /// λ·w per pixel and λ·w·D per pixel.
    lw: Vec<f32>,
    lwd: Vec<f32>,
    inv_eta_u: Vec<f32>,
    inv_eta_v1: Vec<f32>,
    inv_eta_v2: Vec<f32>,
    u: Vec<f32>,
    ub: Vec<f32>,
    v1: Vec<f32>,
    v2: Vec<f32>,
    vb1: Vec<f32>,
    vb2: Vec<f32>,
    p1: Vec<f32>,
    p2: Vec<f32>,
    /// `T p`, written by the dual sweep for the primal sweep.
    tp1: Vec<f32>,
    tp2: Vec<f32>,
    q1: Vec<f32>,
    q2: Vec<f32>,
    q3: Vec<f32>,
    q4: Vec<f32>,
}

impl Solver {
    fn new(
        data: &Plane,
        weight: &Plane,
        guide: &Plane,
        params: &TgvParams,
        init: Plane,
        v_init: Option<(Plane, Plane)>,
    ) -> Self {
        let (w, h) = data.size();
        let n = w * h;
        let t = tensor_from_guide(guide, params.beta, params.gamma);
        let (a1, a0) = (params.alpha1, params.alpha0);
        let mut inv_eta_u = vec![0.0; n];
        let mut inv_eta_v1 = vec![0.0; n];
        let mut inv_eta_v2 = vec![0.0; n];
        (&mut inv_eta_u, &mut inv_eta_v1, &mut inv_eta_v2, &t.a, &t.b, &t.c).into_par_iter().for_each(
            |(eu, ev1, ev2, &a, &b, &c)| {
                let e = a1 * a1 * (a * a + b * b + 2.0 * c * c + (a + c) * (a + c) + (b + c) * (b + c));
                *eu = 1.0 / e.max(1e-12);
                *ev1 = 1.0 / (a1 * a1 * (b * b + c * c) + 4.0 * a0 * a0);
                *ev2 = 1.0 / (a1 * a1 * (a * a + c * c) + 4.0 * a0 * a0);
            },
        );
        let lw: Vec<f32> = weight.as_slice().iter().map(|k| params.lambda * k).collect();
        let lwd: Vec<f32> = lw.iter().zip(data.as_slice()).map(|(l, d)| l * d).collect();
        let u = init.into_vec();
        let (v1, v2) = match v_init {
            Some((a, b)) => (a.into_vec(), b.into_vec()),
            None => (vec![0.0; n], vec![0.0; n]),
        };
        Solver {
            w,
            h,
            alpha0: a0,
            alpha1: a1,
            lambda: params.lambda,
            step_update: params.step_update,
            t,
            lw,
            lwd,
            inv_eta_u,
            inv_eta_v1,
            inv_eta_v2,
            ub: u.clone(),
            u,
            vb1: v1.clone(),
            vb2: v2.clone(),
            v1,
            v2,
            p1: vec![0.0; n],
            p2: vec![0.0; n],
            tp1: vec![0.0; n],
            tp2: vec![0.0; n],
            q1: vec![0.0; n],
            q2: vec![0.0; n],
            q3: vec![0.0; n],
            q4: vec![0.0; n],
        }
    }

    /// Runs up to `max_its` iterations; returns (iterations, last change, energy trace).
    fn run(
        &mut self,
        max_its: usize,
        tol: f32,
        min_its: usize,
        energy_every: usize,
    ) -> (usize, f32, Vec<(usize, f64)>) {
        let (mut tau, mut sigma) = (1.0f32, 1.0f32);
        let mut trace = Vec::new();
        let mut change = f32::INFINITY;
        let mut it = 0;
        while it < max_its {
            let mu =
                if self.step_update && sigma < 1000.0 { 1.0 / (1.0 + 0.7 * tau * self.lambda).sqrt() } else { 1.0 };
            self.dual_step(sigma);
            change = self.primal_step(tau, mu);
            if self.step_update && sigma < 1000.0 {
                tau *= mu;
                sigma /= mu;
            }
            it += 1;
            if energy_every > 0 && it % energy_every == 0 {
                trace.push((it, self.energy()));
            }
            if it >= min_its && change < tol {
                break;
            }
        }
        (it, change, trace)
    }

    fn dual_step(&mut self, sigma: f32) {
        let (w, h) = (self.w, self.h);
        let sp = sigma / 3.0 * self.alpha1;
        let sq = sigma / 2.0 * self.alpha0;
        let (ub, vb1, vb2) = (&self.ub, &self.vb1, &self.vb2);
        let (ta, tb, tc) = (&self.t.a, &self.t.b, &self.t.c);
        (
            self.p1.par_chunks_mut(w),
            self.p2.par_chunks_mut(w),
            self.tp1.par_chunks_mut(w),
            self.tp2.par_chunks_mut(w),
            (
                self.q1.par_chunks_mut(w),
                self.q2.par_chunks_mut(w),
                self.q3.par_chunks_mut(w),
                self.q4.par_chunks_mut(w),
            ),
        )
            .into_par_iter()
            .enumerate()
            .for_each(|(y, (p1, p2, tp1, tp2, (q1, q2, q3, q4)))| {
                let r = y * w;
                let nr = if y + 1 == h { r } else { r + w };
                let (u0, un) = (&ub[r..r + w], &ub[nr..nr + w]);
                let (a0, an) = (&vb1[r..r + w], &vb1[nr..nr + w]);
                let (b0, bn) = (&vb2[r..r + w], &vb2[nr..nr + w]);
                let (ta, tb, tc) = (&ta[r..r + w], &tb[r..r + w], &tc[r..r + w]);
                let (p1, p2, tp1, tp2) = (&mut p1[..w], &mut p2[..w], &mut tp1[..w], &mut tp2[..w]);
                let (q1, q2, q3, q4) = (&mut q1[..w], &mut q2[..w], &mut q3[..w], &mut q4[..w]);
                for x in 0..w {
                    // Forward differences, zero at the last column / row.
                    // ∇u − v on interior differences only: at the last
                    // column (row) the forward difference does not exist and
                    // v does not enter, so affine u with v = ∇u costs 0.
                    let xn = if x + 1 < w { x + 1 } else { x };
                    let z1 = if x + 1 < w { (u0[xn] - u0[x]) - a0[x] } else { 0.0 };
                    let z2 = if y + 1 < h { (un[x] - u0[x]) - b0[x] } else { 0.0 };
                    let (a, b, c) = (ta[x], tb[x], tc[x]);
                    let np1 = p1[x] + sp * (a * z1 + c * z2);
                    let np2 = p2[x] + sp * (c * z1 + b * z2);
                    let inv = 1.0 / (np1 * np1 + np2 * np2).sqrt().max(1.0);
                    let (np1, np2) = (np1 * inv, np2 * inv);
                    p1[x] = np1;
                    p2[x] = np2;
                    tp1[x] = a * np1 + c * np2;
                    tp2[x] = c * np1 + b * np2;
                    let n1 = q1[x] + sq * (a0[xn] - a0[x]);
                    let n2 = q2[x] + sq * (bn[x] - b0[x]);
                    let n3 = q3[x] + sq * (an[x] - a0[x]);
                    let n4 = q4[x] + sq * (b0[xn] - b0[x]);
                    let inv = 1.0 / (n1 * n1 + n2 * n2 + n3 * n3 + n4 * n4).sqrt().max(1.0);
                    q1[x] = n1 * inv;
                    q2[x] = n2 * inv;
                    q3[x] = n3 * inv;
                    q4[x] = n4 * inv;
                }
            });
    }

    /// Primal step; returns the mean absolute change of u.
    fn primal_step(&mut self, tau: f32, theta: f32) -> f32 {
        let (w, h) = (self.w, self.h);
        let (a1, a0) = (self.alpha1, self.alpha0);
        let (tp1, tp2, q1, q2, q3, q4) = (&self.tp1, &self.tp2, &self.q1, &self.q2, &self.q3, &self.q4);
        let (lw, lwd) = (&self.lw, &self.lwd);
        let (ieu, iev1, iev2) = (&self.inv_eta_u, &self.inv_eta_v1, &self.inv_eta_v2);
        let zero = vec![0.0f32; w];
        let total: f64 = (
            self.u.par_chunks_mut(w),
            self.ub.par_chunks_mut(w),
            self.v1.par_chunks_mut(w),
            self.v2.par_chunks_mut(w),
            self.vb1.par_chunks_mut(w),
            self.vb2.par_chunks_mut(w),
        )
            .into_par_iter()
            .enumerate()
            .map(|(y, (u, ub, v1, v2, vb1, vb2))| {
                let r = y * w;
                // Rows of the y-component fields: this row (zero on the last
                // row, where the forward difference is zero) and the row above
                // (zero on the first row).
                fn rows<'a>(f: &'a [f32], zero: &'a [f32], y: usize, h: usize, w: usize) -> (&'a [f32], &'a [f32]) {
                    let r = y * w;
                    let cur = if y + 1 < h { &f[r..r + w] } else { &zero[..w] };
                    let up = if y > 0 { &f[r - w..r] } else { &zero[..w] };
                    (cur, up)
                }
                let row = |f| rows(f, &zero, y, h, w);
                let (t2c, t2u) = row(tp2);
                let (q3c, q3u) = row(q3);
                let (q2c, q2u) = row(q2);
                let (t1, q1r, q4r) = (&tp1[r..r + w], &q1[r..r + w], &q4[r..r + w]);
                let (lw, lwd) = (&lw[r..r + w], &lwd[r..r + w]);
                let (ieu, iev1, iev2) = (&ieu[r..r + w], &iev1[r..r + w], &iev2[r..r + w]);
                let (u, ub, v1, v2, vb1, vb2) =
                    (&mut u[..w], &mut ub[..w], &mut v1[..w], &mut v2[..w], &mut vb1[..w], &mut vb2[..w]);
                let mut acc = 0.0f32;
                for x in 0..w {
                    // x-divergence of a field f: f[x] (0 at the last column) − f[x−1].
                    let last = x + 1 == w;
                    let dxf = |f: &[f32]| -> f32 {
                        let c = if last { 0.0 } else { f[x] };
                        let l = if x > 0 { f[x - 1] } else { 0.0 };
                        c - l
                    };
                    let div_tp = dxf(t1) + (t2c[x] - t2u[x]);
                    let div_q1 = dxf(q1r) + (q3c[x] - q3u[x]);
                    let div_q2 = (q2c[x] - q2u[x]) + dxf(q4r);
                    let tu = tau * ieu[x];
                    let u_old = u[x];
                    let un = (u_old + tu * (a1 * div_tp + lwd[x])) / (1.0 + tu * lw[x]);
                    u[x] = un;
                    ub[x] = un + theta * (un - u_old);
                    acc += (un - u_old).abs();
                    let (v1o, v2o) = (v1[x], v2[x]);
                    // Adjoint of the masked −v in the dual: no T p term at
                    // the last column (v1) / last row (v2).
                    let t1v = if last { 0.0 } else { t1[x] };
                    let nv1 = v1o + tau * iev1[x] * (a1 * t1v + a0 * div_q1);
                    let nv2 = v2o + tau * iev2[x] * (a1 * t2c[x] + a0 * div_q2);
                    v1[x] = nv1;
                    v2[x] = nv2;
                    vb1[x] = nv1 + theta * (nv1 - v1o);
                    vb2[x] = nv2 + theta * (nv2 - v2o);
                }
                acc as f64
            })
            .sum();
        (total / (w * h) as f64) as f32
    }

    /// E(u, v) = α1 Σ |T(∇u − v)| + α0 Σ |ε(v)| + Σ λw (u − D)².
    fn energy(&self) -> f64 {
        let (w, h) = (self.w, self.h);
        (0..h)
            .into_par_iter()
            .map(|y| {
                let mut e = 0.0f64;
                for x in 0..w {
                    let i = y * w + x;
                    let xn = if x + 1 < w { i + 1 } else { i };
                    let yn = if y + 1 < h { i + w } else { i };
                    let z1 = if x + 1 < w { self.u[xn] - self.u[i] - self.v1[i] } else { 0.0 };
                    let z2 = if y + 1 < h { self.u[yn] - self.u[i] - self.v2[i] } else { 0.0 };
                    let t1 = self.t.a[i] * z1 + self.t.c[i] * z2;
                    let t2 = self.t.c[i] * z1 + self.t.b[i] * z2;
                    e += (self.alpha1 * (t1 * t1 + t2 * t2).sqrt()) as f64;
                    let e1 = self.v1[xn] - self.v1[i];
                    let e2 = self.v2[yn] - self.v2[i];
                    let e3 = self.v1[yn] - self.v1[i];
                    let e4 = self.v2[xn] - self.v2[i];
                    e += (self.alpha0 * (e1 * e1 + e2 * e2 + e3 * e3 + e4 * e4).sqrt()) as f64;
                    if self.lw[i] > 0.0 {
                        let d = self.lwd[i] / self.lw[i];
                        e += (self.lw[i] * (self.u[i] - d) * (self.u[i] - d)) as f64;
                    }
                }
                e
            })
            .sum()
    }
}
