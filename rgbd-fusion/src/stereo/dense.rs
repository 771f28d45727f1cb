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
        // Rasterise: pixels whose centre is inside (or on an edge of) the triangle.
        let (minx, maxx) =
            (x0.min(x1).min(x2).floor().max(0.0) as usize, x0.max(x1).max(x2).ceil().min(width as f64 - 1.0) as usize);
        let (miny, maxy) =
            (y0.min(y1).min(y2).floor().max(0.0) as usize, y0.max(y1).max(y2).ceil().min(height as f64 - 1.0) as usize);
        let edge = |ax: f64, ay: f64, bx: f64, by: f64, px: f64, py: f64| (bx - ax) * (py - ay) - (by - ay) * (px - ax);
        let s = det.signum();
        for v in miny..=maxy {
            for u in minx..=maxx {
                let (px, py) = (u as f64, v as f64);
                let e0 = edge(x0, y0, x1, y1, px, py) * s;
                let e1 = edge(x1, y1, x2, y2, px, py) * s;
                let e2 = edge(x2, y2, x0, y0, px, py) * s;
                if e0 >= -1e-9 && e1 >= -1e-9 && e2 >= -1e-9 {
                    index[v * width + u] = id;
                }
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
            let lo = (mu_i - p.sradius).max(p.disp_min);
            let hi = (mu_i + p.sradius).min(p.disp_max);
            let energy = |d: i32| -> Option<i32> {
                let ub = u as i32 + sign * d;
                if ub < 2 || ub >= w as i32 - 2 {
                    return None;
                }
                let c = sad(desc, b.at(ub as usize, v)) as i32;
                let dist = (d - mu_i).unsigned_abs() as usize;
                Some(if d >= lo && d <= hi { c + table[dist.min(table.len() - 1)] } else { c })
            };
            let (mut best, mut best_d) = (i32::MAX, -1);
            let cell = &grid.lists[gy * grid.cells_x + u / grid.size];
            for &d in cell {
                if (d < lo || d > hi)
                    && let Some(e) = energy(d)
                    && e < best
                {
                    best = e;
                    best_d = d;
                }
            }
            for d in lo..=hi {
                if let Some(e) = energy(d)
                    && e < best
                {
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
