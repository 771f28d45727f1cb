//! Sparse support points: robust descriptor matches on a regular candidate
//! grid (texture, uniqueness ratio, left/right consistency), filtered for
//! inconsistency and redundancy, optionally extended to the image corners.

use rayon::prelude::*;

use super::ElasParams;
use super::descriptor::{Descriptors, sad, texture};

/// A support point in left-image coordinates with its integer disparity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SupportPoint {
    /// Column in the left image.
    pub u: i32,
    /// Row.
    pub v: i32,
    /// Disparity (left column − right column).
    pub d: i32,
}

/// Best disparity at `(u, v)` of image `a` against `b`, searching `b` at
/// `u − d` (`sign` = −1, left → right) or `u + d` (`sign` = +1, right → left).
fn match_point(a: &Descriptors, b: &Descriptors, u: usize, v: usize, sign: i32, p: &ElasParams) -> Option<i32> {
    let w = a.width as i32;
    let desc = a.at(u, v);
    if texture(desc) < p.support_texture {
        return None;
    }
    let (mut best, mut best_d, mut second) = (u32::MAX, -1, u32::MAX);
    for d in p.disp_min..=p.disp_max {
        let ub = u as i32 + sign * d;
        if ub < 2 || ub >= w - 2 {
            continue;
        }
        let c = sad(desc, b.at(ub as usize, v));
        if c < best {
            second = best;
            best = c;
            best_d = d;
        } else if c < second {
            second = c;
        }
    }
    if best_d >= 0 && second != u32::MAX && (best as f32) < p.support_threshold * second as f32 {
        Some(best_d)
    } else {
        None
    }
}

/// Support points of a rectified pair (descriptors of left and right).
pub fn support_points(left: &Descriptors, right: &Descriptors, p: &ElasParams) -> Vec<SupportPoint> {
    let (w, h) = (left.width, left.height);
    let step = p.candidate_stepsize.max(1);
    let (gw, gh) = (w / step, h / step);
    // Candidate grid of disparities (-1 = none).
    let mut grid = vec![-1i32; gw * gh];
    grid.par_chunks_mut(gw.max(1)).enumerate().for_each(|(vc, row)| {
        let v = vc * step;
        if v < 2 || v + 2 >= h {
            return;
        }
        for (uc, cell) in row.iter_mut().enumerate() {
            let u = uc * step;
            if u < 2 || u + 2 >= w {
                continue;
            }
            let Some(d) = match_point(left, right, u, v, -1, p) else { continue };
            let ur = u as i32 - d;
            if ur < 2 {
                continue;
            }
            if let Some(d2) = match_point(right, left, ur as usize, v, 1, p)
                && (d - d2).abs() <= p.lr_threshold
            {
                *cell = d;
            }
        }
    });
    remove_inconsistent(&mut grid, gw, gh, p);
    remove_redundant(&mut grid, gw, gh, p);
    let mut pts: Vec<SupportPoint> = grid
        .iter()
        .enumerate()
        .filter(|(_, d)| **d >= 0)
        .map(|(i, &d)| SupportPoint { u: ((i % gw) * step) as i32, v: ((i / gw) * step) as i32, d })
        .collect();
    if p.add_corners && !pts.is_empty() {
        let corners = [(0, 0), (w as i32 - 1, 0), (0, h as i32 - 1), (w as i32 - 1, h as i32 - 1)];
        for (cu, cv) in corners {
            let nearest = pts
                .iter()
                .min_by_key(|s| {
                    let (du, dv) = ((s.u - cu) as i64, (s.v - cv) as i64);
                    du * du + dv * dv
                })
                .copied();
            if let Some(n) = nearest {
                pts.push(SupportPoint { u: cu, v: cv, d: n.d });
            }
        }
    }
    pts
}

/// Drops support points with fewer than `incon_min_support` neighbours
/// (within `incon_window_size` grid cells) of similar disparity.
fn remove_inconsistent(grid: &mut [i32], gw: usize, gh: usize, p: &ElasParams) {
    let r = p.incon_window_size as isize;
    let snapshot = grid.to_vec();
    for v in 0..gh as isize {
        for u in 0..gw as isize {
            let d = snapshot[v as usize * gw + u as usize];
            if d < 0 {
                continue;
            }
            let mut support = 0;
            for v2 in (v - r).max(0)..=(v + r).min(gh as isize - 1) {
                for u2 in (u - r).max(0)..=(u + r).min(gw as isize - 1) {
                    let d2 = snapshot[v2 as usize * gw + u2 as usize];
                    if d2 >= 0 && (d - d2).abs() <= p.incon_threshold {
                        support += 1;
                    }
                }
            }
            // The point itself is counted; libelas requires `incon_min_support` others.
            if support <= p.incon_min_support {
                grid[v as usize * gw + u as usize] = -1;
            }
        }
    }
}

/// Drops points that have similar-disparity points on both sides along a
/// row or a column within `redun_max_dist` cells (they add nothing to the
/// piecewise-planar prior).
fn remove_redundant(grid: &mut [i32], gw: usize, gh: usize, p: &ElasParams) {
    let snapshot = grid.to_vec();
    let at = |u: isize, v: isize| -> i32 {
        if u < 0 || v < 0 || u >= gw as isize || v >= gh as isize { -1 } else { snapshot[v as usize * gw + u as usize] }
    };
    for v in 0..gh as isize {
        for u in 0..gw as isize {
            let d = at(u, v);
            if d < 0 {
                continue;
            }
            let side = |du: isize, dv: isize| -> bool {
                for k in 1..=p.redun_max_dist as isize {
                    let d2 = at(u + k * du, v + k * dv);
                    if d2 >= 0 {
                        return (d - d2).abs() <= p.redun_threshold;
                    }
                }
                false
            };
            if (side(-1, 0) && side(1, 0)) || (side(0, -1) && side(0, 1)) {
                grid[v as usize * gw + u as usize] = -1;
            }
        }
    }
}
