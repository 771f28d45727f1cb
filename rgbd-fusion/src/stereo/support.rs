//! Sparse support points: robust descriptor matches on a regular candidate
//! grid (texture, uniqueness ratio, left/right consistency), filtered for
//! inconsistency and redundancy, optionally extended to the image corners.

use rayon::prelude::*;

use super::ElasParams;
use super::descriptor::{DESC_LEN, Descriptors, sad, texture};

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

/// Margin a support candidate keeps from the border (its window's corners,
/// 2 px away, stay clear of the 2-pixel descriptor border).
pub(crate) const SUPPORT_MARGIN: i32 = 5;
const _: () = assert!(SUPPORT_MARGIN >= 4);

/// One term of a support point's cost: a descriptor of `a`, the row of `b`
/// it is compared along, and its column offset.
type Tap<'a> = (&'a [u8; DESC_LEN], &'a [[u8; DESC_LEN]], i32);

/// Best disparity at `(u, v)` of image `a` against `b`, searching `b` at
/// `u − d` (`sign` = −1, left → right) or `u + d` (`sign` = +1, right → left).
///
/// The cost is the SAD of the centre descriptor, plus those of the corners
/// `(±2, ±2)` of a 5 × 5 window with [`ElasParams::support_corners`]
/// (LIBELAS sums the four corners only).
fn match_point(a: &Descriptors, b: &Descriptors, u: usize, v: usize, sign: i32, p: &ElasParams) -> Option<i32> {
    let (w, h) = (a.width as i32, a.height as i32);
    let (ui, vi) = (u as i32, v as i32);
    if ui < SUPPORT_MARGIN || ui >= w - SUPPORT_MARGIN || vi < SUPPORT_MARGIN || vi >= h - SUPPORT_MARGIN {
        return None;
    }
    let desc = a.at(u, v);
    if texture(desc) < p.support_texture {
        return None;
    }
    // Disparities whose match stays inside `b`'s margin.
    let (lo, hi) = if sign < 0 {
        (ui - (w - SUPPORT_MARGIN - 1), ui - SUPPORT_MARGIN)
    } else {
        (SUPPORT_MARGIN - ui, w - SUPPORT_MARGIN - 1 - ui)
    };
    let (lo, hi) = (lo.max(p.disp_min), hi.min(p.disp_max));
    if hi < lo {
        return None;
    }
    let row = |y: usize| &b.data[y * b.width..(y + 1) * b.width];
    // (descriptor of `a`, row of `b`, column offset) for the centre and the corners.
    let taps: [Tap; 5] = [
        (desc, row(v), 0),
        (a.at(u - 2, v - 2), row(v - 2), -2),
        (a.at(u + 2, v - 2), row(v - 2), 2),
        (a.at(u - 2, v + 2), row(v + 2), -2),
        (a.at(u + 2, v + 2), row(v + 2), 2),
    ];
    // A stack buffer for the usual ranges, the heap for wider ones.
    let n = (hi - lo + 1) as usize;
    let mut stack = [0u32; 512];
    let mut heap = Vec::new();
    let costs: &mut [u32] = if n <= stack.len() {
        &mut stack[..n]
    } else {
        heap.resize(n, 0);
        &mut heap
    };
    let taps = if p.support_corners { &taps[..] } else { &taps[..1] };
    for (k, c) in costs.iter_mut().enumerate() {
        let ub = ui + sign * (lo + k as i32);
        *c = taps.iter().map(|&(da, rb, du)| sad(da, &rb[(ub + du) as usize])).sum();
    }
    let costs = &*costs;
    let (best_k, &best) = costs.iter().enumerate().min_by_key(|(_, c)| **c)?;
    // Second best away from the best match's immediate neighbours, so a
    // disparity between two integers is not rejected as ambiguous (LIBELAS
    // compares with the neighbours too).
    let second =
        costs.iter().enumerate().filter(|(k, _)| k.abs_diff(best_k) > 1).map(|(_, c)| *c).min().unwrap_or(u32::MAX);
    if second != u32::MAX && (best as f32) < p.support_threshold * second as f32 {
        Some(lo + best_k as i32)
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
        for (uc, cell) in row.iter_mut().enumerate() {
            let u = uc * step;
            let Some(d) = match_point(left, right, u, v, -1, p) else { continue };
            let ur = u as i32 - d;
            if ur < SUPPORT_MARGIN {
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
    remove_redundant(&mut grid, gw, gh, p, true);
    remove_redundant(&mut grid, gw, gh, p, false);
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

/// Drops support points with fewer than `incon_min_support` points (itself
/// included) of similar disparity within `incon_window_size` grid cells.
/// In place, in LIBELAS's scan order.
fn remove_inconsistent(grid: &mut [i32], gw: usize, gh: usize, p: &ElasParams) {
    let r = p.incon_window_size as isize;
    for u in 0..gw as isize {
        for v in 0..gh as isize {
            let d = grid[v as usize * gw + u as usize];
            if d < 0 {
                continue;
            }
            // Count up to `incon_min_support` similar points (itself included).
            let mut support = 0;
            'window: for u2 in (u - r).max(0)..=(u + r).min(gw as isize - 1) {
                for v2 in (v - r).max(0)..=(v + r).min(gh as isize - 1) {
                    let d2 = grid[v2 as usize * gw + u2 as usize];
                    if d2 >= 0 && (d - d2).abs() <= p.incon_threshold {
                        support += 1;
                        if support >= p.incon_min_support {
                            break 'window;
                        }
                    }
                }
            }
            if support < p.incon_min_support {
                grid[v as usize * gw + u as usize] = -1;
            }
        }
    }
}

/// Drops points that have a similar-disparity point within `redun_max_dist`
/// cells on both sides along columns (`vertical`) or rows. In place and in
/// scan order, so a run of equal disparities keeps every few points.
fn remove_redundant(grid: &mut [i32], gw: usize, gh: usize, p: &ElasParams, vertical: bool) {
    let dirs: [(isize, isize); 2] = if vertical { [(0, -1), (0, 1)] } else { [(-1, 0), (1, 0)] };
    for u in 0..gw as isize {
        for v in 0..gh as isize {
            let d = grid[v as usize * gw + u as usize];
            if d < 0 {
                continue;
            }
            let redundant = dirs.iter().all(|&(du, dv)| {
                (1..=p.redun_max_dist as isize).any(|k| {
                    let (u2, v2) = (u + k * du, v + k * dv);
                    if u2 < 0 || v2 < 0 || u2 >= gw as isize || v2 >= gh as isize {
                        return false;
                    }
                    let d2 = grid[v2 as usize * gw + u2 as usize];
                    d2 >= 0 && (d - d2).abs() <= p.redun_threshold
                })
            });
            if redundant {
                grid[v as usize * gw + u as usize] = -1;
            }
        }
    }
}
