//! The colour-guided fill the APC 2016 robot used during the competition
//! (the paper's "old filling method"): Levin-style colorization.
//!
//! Every pixel without data must equal a weighted mean of its 3 × 3
//! neighbours, `u_r = Σ_s w_rs u_s` with
//! `w_rs ∝ exp(−(ΔI²)^1.2 / σ_r²)` (normalised per pixel; `σ_r²` the
//! guide's variance in the window, floored at 2e-7); pixels with data are
//! fixed. The resulting sparse linear system in the unknown pixels is solved
//! with faer's BiCGSTAB (memory linear in the pixels; the sparse LU used
//! before needed 8.6 GB for one 1376 × 1088 image), started from each row's
//! nearest known value.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::matrix_free::IdentityPrecond;
use faer::matrix_free::bicgstab::{BicgParams, bicgstab, bicgstab_scratch};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, Par};

use crate::error::{Result, UpsampleError};
use crate::plane::Plane;

/// Iteration limit of the linear solver.
pub const MAX_ITERATIONS: usize = 20_000;

/// Fills the pixels with zero weight from the pixels with positive weight
/// (which are kept exactly), guided by `guide` (grey values, e.g. in [0, 1]).
///
/// # Errors
/// Size mismatch, NaN input, [`UpsampleError::NoData`] when no pixel has
/// data, [`UpsampleError::Solver`] if the iteration does not converge (to a
/// relative residual of 1e-8 within [`MAX_ITERATIONS`]).
pub fn colorization_fill(data: &Plane, weight: &Plane, guide: &Plane) -> Result<Plane> {
    let size = data.size();
    weight.check_size("weight vs data", size)?;
    guide.check_size("guide vs data", size)?;
    guide.check_finite("guide")?;
    weight.check_finite("weight")?;
    let (w, h) = size;
    let known: Vec<bool> = weight.as_slice().iter().map(|&k| k > 0.0).collect();
    if !known.iter().any(|&k| k) {
        return Err(UpsampleError::NoData);
    }
    for (i, &k) in known.iter().enumerate() {
        if k && !data.as_slice()[i].is_finite() {
            return Err(UpsampleError::NonFinite { what: "data", x: i % w, y: i / w });
        }
    }
    // Unknown pixels get consecutive indices.
    let mut index = vec![usize::MAX; w * h];
    let mut n = 0;
    for (i, &k) in known.iter().enumerate() {
        if !k {
            index[i] = n;
            n += 1;
        }
    }
    let mut out = data.as_slice().to_vec();
    if n == 0 {
        return Plane::new(w, h, out);
    }
    let (a, b) = system(data.as_slice(), &known, &index, n, guide.as_slice(), w)?;
    let mut x = row_nearest_start(data.as_slice(), &known, &index, n, w);
    let precond = IdentityPrecond { dim: n };
    let par = Par::rayon(0);
    let params = BicgParams { rel_tolerance: 1e-8, max_iters: MAX_ITERATIONS, ..Default::default() };
    let mut buf = MemBuffer::new(bicgstab_scratch(precond, precond, &a, 1, par));
    bicgstab(x.as_mut(), precond, precond, &a, b.as_ref(), params, |_| {}, par, MemStack::new(&mut buf))
        .map_err(|e| UpsampleError::Solver(format!("BiCGSTAB: {e:?}")))?;
    for (i, &k) in known.iter().enumerate() {
        if !k {
            out[i] = x[(index[i], 0)] as f32;
        }
    }
    Plane::new(w, h, out)
}

/// The sparse system `A u = b` in the `n` unknown pixels (`index`: each
/// unknown pixel's row, `usize::MAX` for known ones) of a `w`-wide image:
/// each row says `u_r − Σ_s w_rs u_s = 0`, the known neighbours' terms moved
/// to `b`.
fn system(
    data: &[f32],
    known: &[bool],
    index: &[usize],
    n: usize,
    g: &[f32],
    w: usize,
) -> Result<(SparseColMat<usize, f64>, Mat<f64>)> {
    let h = known.len() / w;
    let mut triplets = Vec::with_capacity(9 * n);
    let mut rhs = vec![0.0f64; n];
    let mut nb = Vec::with_capacity(8);
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if known[i] {
                continue;
            }
            let r = index[i];
            nb.clear();
            let (mut sum, mut sum2, mut cnt) = (0.0f64, 0.0f64, 0.0f64);
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let (xx, yy) = (x as i64 + dx, y as i64 + dy);
                    if xx < 0 || yy < 0 || xx >= w as i64 || yy >= h as i64 {
                        continue;
                    }
                    let j = yy as usize * w + xx as usize;
                    let v = g[j] as f64;
                    sum += v;
                    sum2 += v * v;
                    cnt += 1.0;
                    if j != i {
                        nb.push(j);
                    }
                }
            }
            let var = (sum2 / cnt - (sum / cnt).powi(2)).max(2e-7);
            let gi = g[i] as f64;
            let wts: Vec<f64> = nb.iter().map(|&j| (-((g[j] as f64 - gi).powi(2)).powf(1.2) / var).exp()).collect();
            let total: f64 = wts.iter().sum();
            triplets.push(Triplet::new(r, r, 1.0f64));
            for (&j, &wt) in nb.iter().zip(&wts) {
                let wn = if total > 0.0 { wt / total } else { 1.0 / nb.len() as f64 };
                if known[j] {
                    rhs[r] += wn * data[j] as f64;
                } else {
                    triplets.push(Triplet::new(r, index[j], -wn));
                }
            }
        }
    }
    let a = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &triplets)
        .map_err(|e| UpsampleError::Solver(format!("{e:?}")))?;
    Ok((a, Mat::<f64>::from_fn(n, 1, |i, _| rhs[i])))
}

/// The solver's start: each unknown pixel takes the nearest known value of
/// its row (the mean of all known values in a row without any).
fn row_nearest_start(data: &[f32], known: &[bool], index: &[usize], n: usize, w: usize) -> Mat<f64> {
    let h = known.len() / w;
    let (sum, count) = (0..w * h).filter(|&i| known[i]).fold((0.0f64, 0usize), |(s, c), i| (s + data[i] as f64, c + 1));
    let mean = sum / count as f64;
    let mut x = Mat::<f64>::zeros(n, 1);
    for y in 0..h {
        // Known columns of the row, ascending; `next` indexes the first one
        // at or right of the current pixel (ties go to the left one).
        let row: Vec<usize> = (0..w).filter(|&x| known[y * w + x]).collect();
        let mut next = 0;
        for xx in 0..w {
            let i = y * w + xx;
            while next < row.len() && row[next] < xx {
                next += 1;
            }
            if known[i] {
                continue;
            }
            let left = next.checked_sub(1).map(|j| row[j]);
            let right = row.get(next).copied();
            let nearest = match (left, right) {
                (Some(l), Some(r)) => Some(if xx - l <= r - xx { l } else { r }),
                (l, r) => l.or(r),
            };
            x[(index[i], 0)] = nearest.map_or(mean, |k| data[y * w + k] as f64);
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fills_constant_and_respects_guide_edges() {
        let (w, h) = (30, 20);
        let guide = Plane::from_fn(w, h, |x, _| if x < 15 { 0.2 } else { 0.8 });
        let data = Plane::from_fn(w, h, |x, _| if x < 15 { 1.0 } else { 3.0 });
        // Data only in columns 2 and 27.
        let weight = Plane::from_fn(w, h, |x, _| if x == 2 || x == 27 { 1.0 } else { 0.0 });
        let out = colorization_fill(&data, &weight, &guide).unwrap();
        for y in 0..h {
            // The guide edge mostly separates the two sides (a few per cent
            // of weight leaks across it, as in the robot's implementation).
            assert!((out.at(5, y) - 1.0).abs() < 0.15, "{}", out.at(5, y));
            assert!((out.at(24, y) - 3.0).abs() < 0.15, "{}", out.at(24, y));
        }
        // Constant data is reproduced exactly (rows of the system sum to 1).
        let c = colorization_fill(&Plane::filled(w, h, 0.7), &weight, &guide).unwrap();
        assert!(c.as_slice().iter().all(|v| (v - 0.7).abs() < 1e-5));
        assert!(matches!(colorization_fill(&data, &Plane::filled(w, h, 0.0), &guide), Err(UpsampleError::NoData)));
    }
}
