//! Dense MAP matching against the piecewise-planar prior of the Delaunay
//! triangulated support points (ELAS, Geiger et al. 2010).

use rayon::prelude::*;
use spade::{DelaunayTriangulation, Point2, Triangulation};

use super::ElasParams;
use super::descriptor::{Descriptors, sad, texture};
use super::support::SupportPoint;

/// Invalid disparity marker in the integer maps.
pub const NONE: f32 = -1.0;

/// A plane `d = a·u + b·v + c`.
#[derive(Debug, Clone, Copy)]
struct Plane {
    a: f32,
    b: f32,
    c: f32,
}

/// Plane index per pixel (`u32::MAX` outside the triangulation) and the planes.
struct Prior {
    index: Vec<u32>,
    planes: Vec<Plane>,
}

/// Triangulates `(x, v, d)` points and rasterises their planes over a
/// `width × height` image.
fn prior(points: &[(f64, f64, f64)], width: usize, height: usize) -> Prior {
    let mut index = vec![u32::MAX; width * height];
    let mut planes = Vec::new();
    let mut tri: DelaunayTriangulation<Point2<f64>> = DelaunayTriangulation::new();
    let mut disp = Vec::with_capacity(points.len());
    let mut handles = std::collections::HashMap::new();
    for &(x, y, d) in points {
        if let Ok(h) = tri.insert(Point2::new(x, y)) {
            // A duplicate position returns the existing vertex: the last disparity wins.
            handles.insert(h.index(), disp.len());
            disp.push(d);
        }
    }
    for face in tri.inner_faces() {
        let vs = face.vertices();
        let p: Vec<(f64, f64, f64)> = vs
            .iter()
            .map(|v| {
                let pos = v.position();
                (pos.x, pos.y, disp[handles[&v.fix().index()]])
            })
            .collect();
        // Solve [u v 1] [a b c]^T = d for the three corners.
        let (x0, y0, d0) = p[0];
        let (x1, y1, d1) = p[1];
        let (x2, y2, d2) = p[2];
        let det = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0);
        if det.abs() < 1e-9 {
            continue;
        }
        let a = ((d1 - d0) * (y2 - y0) - (d2 - d0) * (y1 - y0)) / det;
        let b = ((x1 - x0) * (d2 - d0) - (x2 - x0) * (d1 - d0)) / det;
        let c = d0 - a * x0 - b * y0;
        let id = planes.len() as u32;
        planes.push(Plane { a: a as f32, b: b as f32, c: c as f32 });
        // Rasterise by scanlines: pixel centres inside or on the triangle.
        let corners = [(x0, y0), (x1, y1), (x2, y2)];
        let miny = y0.min(y1).min(y2).ceil().max(0.0) as usize;
        let maxy = (y0.max(y1).max(y2).floor() as isize).min(height as isize - 1);
        for v in miny as isize..=maxy {
            let y = v as f64;
            let (mut xl, mut xr) = (f64::MAX, f64::MIN);
            for k in 0..3 {
                let (ax, ay) = corners[k];
                let (bx, by) = corners[(k + 1) % 3];
                if (ay - y) * (by - y) > 0.0 {
                    continue; // the edge does not cross this row
                }
                if ay == by {
                    xl = xl.min(ax.min(bx));
                    xr = xr.max(ax.max(bx));
                } else {
                    let x = ax + (y - ay) * (bx - ax) / (by - ay);
                    xl = xl.min(x);
                    xr = xr.max(x);
                }
            }
            if xl > xr {
                continue;
            }
            let (ul, ur) =
                ((xl - 1e-9).ceil().max(0.0) as usize, ((xr + 1e-9).floor() as isize).min(width as isize - 1));
            let row = &mut index[v as usize * width..(v as usize + 1) * width];
            for u in ul as isize..=ur {
                row[u as usize] = id;
            }
        }
    }
    Prior { index, planes }
}

/// Candidate disparities per `grid_size` cell: every support disparity ±1
/// of the cell and its 8 neighbours.
struct Grid {
    cells_x: usize,
    size: usize,
    lists: Vec<Vec<i32>>,
}

fn grid(points: &[(f64, f64, f64)], width: usize, height: usize, p: &ElasParams) -> Grid {
    let size = p.grid_size.max(1);
    let (cx, cy) = (width.div_ceil(size), height.div_ceil(size));
    let nd = (p.disp_max + 2) as usize;
    let mut flags = vec![false; cx * cy * nd];
    for &(x, y, d) in points {
        let (gx, gy) = ((x.max(0.0) as usize / size).min(cx - 1), (y.max(0.0) as usize / size).min(cy - 1));
        let d = d.round() as i32;
        for ny in gy.saturating_sub(1)..=(gy + 1).min(cy - 1) {
            for nx in gx.saturating_sub(1)..=(gx + 1).min(cx - 1) {
                for dd in (d - 1).max(p.disp_min)..=(d + 1).min(p.disp_max) {
                    flags[(ny * cx + nx) * nd + dd as usize] = true;
                }
            }
        }
    }
    let lists = (0..cx * cy).map(|c| (0..nd).filter(|&d| flags[c * nd + d]).map(|d| d as i32).collect()).collect();
    Grid { cells_x: cx, size, lists }
}

/// The prior bonus table `P[|d − μ|] = (log γ − log(γ + exp(−Δ²/2σ²))) / β`
/// (≤ 0, in descriptor-SAD units); all zero for `β ≤ 0`.
fn prior_table(p: &ElasParams) -> Vec<i32> {
    let n = (p.disp_max - p.disp_min + 2).max(2) as usize;
    (0..n)
        .map(|i| {
            if p.beta <= 0.0 {
                return 0;
            }
            let x = i as f32;
            let e = (-x * x / (2.0 * p.sigma * p.sigma)).exp();
            ((p.gamma.ln() - (p.gamma + e).ln()) / p.beta) as i32
        })
        .collect()
}

/// Dense disparities of image `a` against `b` (`sign` −1: `a` is the left
/// image and matches at `u − d`; +1: `a` is the right image). Sub-pixel
/// refinement by a parabola through the energies at `d − 1, d, d + 1` when
/// `p.subpixel`.
pub fn dense(a: &Descriptors, b: &Descriptors, support: &[SupportPoint], sign: i32, p: &ElasParams) -> Vec<f32> {
    let (w, h) = (a.width, a.height);
    // Support points in `a`'s coordinates.
    let pts: Vec<(f64, f64, f64)> = support
        .iter()
        .map(|s| (if sign < 0 { s.u } else { s.u - s.d } as f64, s.v as f64, s.d as f64))
        .filter(|q| q.0 >= 0.0)
        .collect();
    let mut out = vec![NONE; w * h];
    if pts.len() < 3 {
        return out;
    }
    let prior = prior(&pts, w, h);
    let grid = grid(&pts, w, h, p);
    let table = prior_table(p);
    out.par_chunks_mut(w).enumerate().for_each(|(v, row)| {
        if v < 2 || v + 2 >= h {
            return;
        }
        let gy = v / grid.size;
        let b_row = &b.data[v * w..(v + 1) * w];
        for u in 2..w - 2 {
            let pi = prior.index[v * w + u];
            if pi == u32::MAX {
                continue;
            }
            let desc = a.at(u, v);
            if p.match_texture > 0 && texture(desc) < p.match_texture {
                continue;
            }
            let pl = prior.planes[pi as usize];
            let mu = pl.a * u as f32 + pl.b * v as f32 + pl.c;
            let mu_i = mu.round() as i32;
            // Disparities whose match stays inside `b`'s descriptor area.
            let (dmin_ok, dmax_ok) = if sign < 0 {
                (u as i32 - (w as i32 - 3), u as i32 - 2)
            } else {
                (2 - u as i32, w as i32 - 3 - u as i32)
            };
            let (dmin_ok, dmax_ok) = (dmin_ok.max(p.disp_min), dmax_ok.min(p.disp_max));
            let lo = (mu_i - p.sradius).max(dmin_ok);
            let hi = (mu_i + p.sradius).min(dmax_ok);
            let cost = |d: i32| sad(desc, &b_row[(u as i32 + sign * d) as usize]) as i32;
            let energy = |d: i32| -> Option<i32> {
                if d < dmin_ok || d > dmax_ok {
                    return None;
                }
                let c = cost(d);
                Some(if d >= lo && d <= hi {
                    c + table[((d - mu_i).unsigned_abs() as usize).min(table.len() - 1)]
                } else {
                    c
                })
            };
            let (mut best, mut best_d) = (i32::MAX, -1);
            let cell = &grid.lists[gy * grid.cells_x + u / grid.size];
            for &d in cell {
                if d >= dmin_ok && d <= dmax_ok && (d < lo || d > hi) {
                    let e = cost(d);
                    if e < best {
                        best = e;
                        best_d = d;
                    }
                }
            }
            let last = table.len() - 1;
            for d in lo..=hi {
                let e = cost(d) + table[((d - mu_i).unsigned_abs() as usize).min(last)];
                if e < best {
                    best = e;
                    best_d = d;
                }
            }
            if best_d < 0 {
                continue;
            }
            let mut dv = best_d as f32;
            if p.subpixel
                && let (Some(em), Some(ep)) = (energy(best_d - 1), energy(best_d + 1))
            {
                let denom = (em - 2 * best + ep) as f32;
                if denom > 0.0 {
                    dv += (0.5 * (em - ep) as f32 / denom).clamp(-0.5, 0.5);
                }
            }
            row[u] = dv;
        }
    });
    out
}
