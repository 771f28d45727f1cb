//! The per-resolution primal–dual solver and its row kernels.

use rayon::prelude::*;

use crate::plane::Plane;
use crate::tensor::{Tensor, tensor_from_guides};
use crate::tgv::TgvParams;

/// Solver state for one resolution (all buffers allocated once).
pub(crate) struct Solver {
    w: usize,
    h: usize,
    alpha0: f32,
    alpha1: f32,
    lambda: f32,
    step_update: bool,
    /// Bounds of `u` (normalised depth): `[0, 1]` = the data's range
    /// ([`TgvParams::clamp_to_data_range`]), or unbounded.
    u_range: (f32, f32),
    t: Tensor,
    /// λ·w per pixel and λ·w·D per pixel.
    lw: Vec<f32>,
    lwd: Vec<f32>,
    inv_eta_u: Vec<f32>,
    inv_eta_v1: Vec<f32>,
    inv_eta_v2: Vec<f32>,
    pub(crate) u: Vec<f32>,
    ub: Vec<f32>,
    pub(crate) v1: Vec<f32>,
    pub(crate) v2: Vec<f32>,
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
    pub(crate) fn new(
        data: &Plane,
        weight: &Plane,
        guide: &[Plane],
        params: &TgvParams,
        init: Plane,
        v_init: Option<(Plane, Plane)>,
    ) -> Self {
        let (w, h) = data.size();
        let n = w * h;
        let t = tensor_from_guides(guide, params.beta, params.gamma);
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
            u_range: if params.clamp_to_data_range { (0.0, 1.0) } else { (f32::NEG_INFINITY, f32::INFINITY) },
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
    pub(crate) fn run(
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
        let k = DualCoef { sp: sigma / 3.0 * self.alpha1, sq: sigma / 2.0 * self.alpha0 };
        let (ub, vb1, vb2) = (&self.ub, &self.vb1, &self.vb2);
        let t = &self.t;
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
            .with_min_len(rows_per_task(w))
            .for_each(|(y, (p1, p2, tp1, tp2, (q1, q2, q3, q4)))| {
                let r = y * w;
                let nr = if y + 1 == h { r } else { r + w };
                let row = |f| two_rows(f, r, nr, w);
                let (u0, un) = row(ub);
                let (a0, an) = row(vb1);
                let (b0, bn) = row(vb2);
                let inp = DualIn { u0, un, a0, an, b0, bn, ta: &t.a[r..r + w], tb: &t.b[r..r + w], tc: &t.c[r..r + w] };
                let out = DualOut { p1, p2, tp1, tp2, q1, q2, q3, q4 };
                dual_row(&k, y + 1 < h, &inp, out);
            });
    }

    /// Primal step; returns the mean absolute change of u.
    fn primal_step(&mut self, tau: f32, theta: f32) -> f32 {
        let (w, h) = (self.w, self.h);
        let (lo, hi) = self.u_range;
        let k = PrimalCoef { a1: self.alpha1, a0: self.alpha0, tau, theta, lo, hi };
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
            .with_min_len(rows_per_task(w))
            .map(|(y, (u, ub, v1, v2, vb1, vb2))| {
                let r = y * w;
                // Rows of the y-component fields: this row (zero on the last
                // row, where the forward difference is zero) and the row above
                // (zero on the first row).
                let rows = |f| row_and_above(f, &zero, y, h, w);
                let (t2c, t2u) = rows(tp2);
                let (q3c, q3u) = rows(q3);
                let (q2c, q2u) = rows(q2);
                let row = |f| one_row(f, r, w);
                let inp = PrimalIn {
                    t1: row(tp1),
                    t2c,
                    t2u,
                    q1: row(q1),
                    q4: row(q4),
                    q2c,
                    q2u,
                    q3c,
                    q3u,
                    lw: row(lw),
                    lwd: row(lwd),
                    ieu: row(ieu),
                    iev1: row(iev1),
                    iev2: row(iev2),
                };
                primal_row(&k, &inp, PrimalOut { u, ub, v1, v2, vb1, vb2 }) as f64
            })
            .sum();
        (total / (w * h) as f64) as f32
    }

    /// E(u, v) = α1 Σ |T(∇u − v)| + α0 Σ |ε(v)| + Σ λw (u − D)².
    pub(crate) fn energy(&self) -> f64 {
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

/// Dual step sizes (σ/η_p·α1, σ/η_q·α0).
struct DualCoef {
    sp: f32,
    sq: f32,
}

/// One row of the dual inputs: `ū`, `v̄1`, `v̄2` on this row and the next
/// (the same row on the last one) and the tensor.
struct DualIn<'a> {
    u0: &'a [f32],
    un: &'a [f32],
    a0: &'a [f32],
    an: &'a [f32],
    b0: &'a [f32],
    bn: &'a [f32],
    ta: &'a [f32],
    tb: &'a [f32],
    tc: &'a [f32],
}

/// One row of the dual variables (`p`, `q`) and of `T p` for the primal.
struct DualOut<'a> {
    p1: &'a mut [f32],
    p2: &'a mut [f32],
    tp1: &'a mut [f32],
    tp2: &'a mut [f32],
    q1: &'a mut [f32],
    q2: &'a mut [f32],
    q3: &'a mut [f32],
    q4: &'a mut [f32],
}

/// Dual update of one pixel from its forward differences: `z = ∇ū − v̄`
/// and `e = ε(v̄)`, with the projections onto the unit balls.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn dual_px(
    k: &DualCoef,
    (z1, z2): (f32, f32),
    e: [f32; 4],
    (a, b, c): (f32, f32, f32),
    p1: &mut f32,
    p2: &mut f32,
    tp: (&mut f32, &mut f32),
    q: [&mut f32; 4],
) {
    let np1 = *p1 + k.sp * (a * z1 + c * z2);
    let np2 = *p2 + k.sp * (c * z1 + b * z2);
    let inv = 1.0 / (np1 * np1 + np2 * np2).sqrt().max(1.0);
    let (np1, np2) = (np1 * inv, np2 * inv);
    *p1 = np1;
    *p2 = np2;
    *tp.0 = a * np1 + c * np2;
    *tp.1 = c * np1 + b * np2;
    let [q1, q2, q3, q4] = q;
    let n1 = *q1 + k.sq * e[0];
    let n2 = *q2 + k.sq * e[1];
    let n3 = *q3 + k.sq * e[2];
    let n4 = *q4 + k.sq * e[3];
    let inv = 1.0 / (n1 * n1 + n2 * n2 + n3 * n3 + n4 * n4).sqrt().max(1.0);
    *q1 = n1 * inv;
    *q2 = n2 * inv;
    *q3 = n3 * inv;
    *q4 = n4 * inv;
}

/// Dual update of one row. Forward differences are zero at the last column
/// (and, when `has_next` is false, the last row); there `v` does not enter
/// `∇u − v` either, so affine `u` with `v = ∇u` costs 0. The interior runs
/// branch-free over equal-length slices so it vectorises.
fn dual_row(k: &DualCoef, has_next: bool, i: &DualIn<'_>, o: DualOut<'_>) {
    let w = i.u0.len();
    let ky = if has_next { 1.0 } else { 0.0 };
    let m = w - 1;
    let DualOut { p1, p2, tp1, tp2, q1, q2, q3, q4 } = o;
    {
        let (u0, u0n, un) = (&i.u0[..m], &i.u0[1..=m], &i.un[..m]);
        let (a0, a0n, an) = (&i.a0[..m], &i.a0[1..=m], &i.an[..m]);
        let (b0, b0n, bn) = (&i.b0[..m], &i.b0[1..=m], &i.bn[..m]);
        let (ta, tb, tc) = (&i.ta[..m], &i.tb[..m], &i.tc[..m]);
        let (p1, p2, tp1, tp2) = (&mut p1[..m], &mut p2[..m], &mut tp1[..m], &mut tp2[..m]);
        let (q1, q2, q3, q4) = (&mut q1[..m], &mut q2[..m], &mut q3[..m], &mut q4[..m]);
        for x in 0..m {
            let z = ((u0n[x] - u0[x]) - a0[x], ky * ((un[x] - u0[x]) - b0[x]));
            let e = [a0n[x] - a0[x], bn[x] - b0[x], an[x] - a0[x], b0n[x] - b0[x]];
            dual_px(
                k,
                z,
                e,
                (ta[x], tb[x], tc[x]),
                &mut p1[x],
                &mut p2[x],
                (&mut tp1[x], &mut tp2[x]),
                [&mut q1[x], &mut q2[x], &mut q3[x], &mut q4[x]],
            );
        }
    }
    // Last column: no x-differences.
    let x = m;
    let z = (0.0, ky * ((i.un[x] - i.u0[x]) - i.b0[x]));
    let e = [0.0, i.bn[x] - i.b0[x], i.an[x] - i.a0[x], 0.0];
    let [q1, q2, q3, q4] = [&mut q1[x], &mut q2[x], &mut q3[x], &mut q4[x]];
    dual_px(k, z, e, (i.ta[x], i.tb[x], i.tc[x]), &mut p1[x], &mut p2[x], (&mut tp1[x], &mut tp2[x]), [q1, q2, q3, q4]);
}

/// Primal step coefficients.
struct PrimalCoef {
    a1: f32,
    a0: f32,
    tau: f32,
    theta: f32,
    /// Bounds of `u`: the data prox is followed by the projection onto
    /// `[lo, hi]` (the prox of data term + box indicator, both separable).
    lo: f32,
    hi: f32,
}

/// One row of the primal inputs. `*c` / `*u` are the y-component fields on
/// this row (zeros on the last row) and the row above (zeros on the first).
struct PrimalIn<'a> {
    t1: &'a [f32],
    t2c: &'a [f32],
    t2u: &'a [f32],
    q1: &'a [f32],
    q4: &'a [f32],
    q2c: &'a [f32],
    q2u: &'a [f32],
    q3c: &'a [f32],
    q3u: &'a [f32],
    lw: &'a [f32],
    lwd: &'a [f32],
    ieu: &'a [f32],
    iev1: &'a [f32],
    iev2: &'a [f32],
}

impl PrimalIn<'_> {
    /// Columns `a..b`.
    fn range(&self, a: usize, b: usize) -> PrimalIn<'_> {
        PrimalIn {
            t1: &self.t1[a..b],
            t2c: &self.t2c[a..b],
            t2u: &self.t2u[a..b],
            q1: &self.q1[a..b],
            q4: &self.q4[a..b],
            q2c: &self.q2c[a..b],
            q2u: &self.q2u[a..b],
            q3c: &self.q3c[a..b],
            q3u: &self.q3u[a..b],
            lw: &self.lw[a..b],
            lwd: &self.lwd[a..b],
            ieu: &self.ieu[a..b],
            iev1: &self.iev1[a..b],
            iev2: &self.iev2[a..b],
        }
    }
}

/// One row of the primal variables and their over-relaxed copies.
struct PrimalOut<'a> {
    u: &'a mut [f32],
    ub: &'a mut [f32],
    v1: &'a mut [f32],
    v2: &'a mut [f32],
    vb1: &'a mut [f32],
    vb2: &'a mut [f32],
}

impl PrimalOut<'_> {
    /// Columns `a..b`.
    fn range(&mut self, a: usize, b: usize) -> PrimalOut<'_> {
        PrimalOut {
            u: &mut self.u[a..b],
            ub: &mut self.ub[a..b],
            v1: &mut self.v1[a..b],
            v2: &mut self.v2[a..b],
            vb1: &mut self.vb1[a..b],
            vb2: &mut self.vb2[a..b],
        }
    }
}

/// Primal update of pixel `x` given its x-divergence terms
/// `dx = (Δ T p₁, Δ q1, Δ q4)` and `T p₁` as seen by `v1` (0 on the last
/// column); returns `|Δu|`.
#[inline(always)]
fn primal_px(k: &PrimalCoef, i: &PrimalIn<'_>, o: &mut PrimalOut<'_>, x: usize, dx: [f32; 3], t1v: f32) -> f32 {
    let div_tp = dx[0] + (i.t2c[x] - i.t2u[x]);
    let div_q1 = dx[1] + (i.q3c[x] - i.q3u[x]);
    let div_q2 = (i.q2c[x] - i.q2u[x]) + dx[2];
    let tu = k.tau * i.ieu[x];
    let u_old = o.u[x];
    let un = (u_old + tu * (k.a1 * div_tp + i.lwd[x])) / (1.0 + tu * i.lw[x]);
    // Plain comparisons (not f32::max/min, whose NaN rules cost extra
    // instructions in this loop); u is finite here.
    let un = if un < k.lo {
        k.lo
    } else if un > k.hi {
        k.hi
    } else {
        un
    };
    o.u[x] = un;
    o.ub[x] = un + k.theta * (un - u_old);
    let (v1o, v2o) = (o.v1[x], o.v2[x]);
    let nv1 = v1o + k.tau * i.iev1[x] * (k.a1 * t1v + k.a0 * div_q1);
    let nv2 = v2o + k.tau * i.iev2[x] * (k.a1 * i.t2c[x] + k.a0 * div_q2);
    o.v1[x] = nv1;
    o.v2[x] = nv2;
    o.vb1[x] = nv1 + k.theta * (nv1 - v1o);
    o.vb2[x] = nv2 + k.theta * (nv2 - v2o);
    (un - u_old).abs()
}

/// Primal update + data prox + over-relaxation of one row; returns the sum
/// of `|Δu|`. The x-divergence of a field `f` is `f[x] − f[x−1]` with
/// `f[−1] = 0` and `f[w−1] = 0`; the interior runs without branches.
fn primal_row(k: &PrimalCoef, i: &PrimalIn<'_>, o: PrimalOut<'_>) -> f32 {
    let w = i.t1.len();
    let mut o = o;
    if w == 1 {
        return primal_px(k, i, &mut o, 0, [0.0; 3], 0.0);
    }
    let mut acc = primal_px(k, i, &mut o, 0, [i.t1[0], i.q1[0], i.q4[0]], i.t1[0]);
    // Interior 1..m: re-slice everything to one length so bounds checks
    // vanish and the loop vectorises.
    let m = w - 1;
    {
        let (ii, mut oo) = (i.range(1, m), o.range(1, m));
        let n = m - 1;
        let (t1l, q1l, q4l) = (&i.t1[..n], &i.q1[..n], &i.q4[..n]);
        let (t1, q1, q4) = (&ii.t1[..n], &ii.q1[..n], &ii.q4[..n]);
        for x in 0..n {
            acc += primal_px(k, &ii, &mut oo, x, [t1[x] - t1l[x], q1[x] - q1l[x], q4[x] - q4l[x]], t1[x]);
        }
    }
    let l = m - 1;
    acc + primal_px(k, i, &mut o, m, [-i.t1[l], -i.q1[l], -i.q4[l]], 0.0)
}

/// Row `r..r + w` of `f`.
fn one_row(f: &[f32], r: usize, w: usize) -> &[f32] {
    &f[r..r + w]
}

/// Rows starting at `r` and at `nr` of `f`.
fn two_rows(f: &[f32], r: usize, nr: usize, w: usize) -> (&[f32], &[f32]) {
    (&f[r..r + w], &f[nr..nr + w])
}

/// Row `y` of `f` (zeros on the last row) and the row above (zeros on the
/// first row).
fn row_and_above<'a>(f: &'a [f32], zero: &'a [f32], y: usize, h: usize, w: usize) -> (&'a [f32], &'a [f32]) {
    let r = y * w;
    let cur = if y + 1 < h { &f[r..r + w] } else { zero };
    let up = if y > 0 { &f[r - w..r] } else { zero };
    (cur, up)
}

/// Rows per rayon task: at least ~8k pixels, so small pyramid levels are
/// not dominated by task overhead.
fn rows_per_task(w: usize) -> usize {
    (8192 / w.max(1)).max(1)
}
