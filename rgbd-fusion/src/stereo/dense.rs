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

/// Integer MAP disparities of one image, with what sub-pixel refinement of
/// them needs.
pub struct Dense {
    /// Integer disparities ([`NONE`] where unmatched).
    pub disp: Vec<f32>,
    sign: i32,
    width: usize,
}

impl Dense {
    /// The sub-pixel offset of the match at `(u, v)` of image `a` against
    /// `b` (the descriptors it was matched with): the offset of the
    /// equiangular fit ([`subpixel_offset`]), `None` unless the matching cost
    /// has a strict minimum at the integer disparity.
    pub fn offset(&self, a: &Descriptors, b: &Descriptors, u: usize, v: usize, p: &ElasParams) -> Option<f32> {
        let i = v * self.width + u;
        let d = *self.disp.get(i)?;
        if d < 0.0 {
            return None;
        }
        let (d, ui, w) = (d as i32, u as i32, self.width as i32);
        // Both neighbours inside the searched range and `b`'s descriptor area.
        let (lo, hi) = if self.sign < 0 { (ui - (w - 3), ui - 2) } else { (2 - ui, w - 3 - ui) };
        if d <= lo.max(p.disp_min) || d >= hi.min(p.disp_max) {
            return None;
        }
        let (desc, j) = (a.at(u, v), (ui + self.sign * d) as usize);
        let b_row = &b.data[v * self.width..(v + 1) * self.width];
        // Costs at b's pixels j − 1, j, j + 1 (disparities d ± 1 in the order of the sign).
        let mut c = [0i32; 3];
        for (k, ck) in c.iter_mut().enumerate() {
            *ck = sad(desc, &b_row[j + k - 1]) as i32;
        }
        let (cm, c0, cp) = if self.sign < 0 { (c[2], c[1], c[0]) } else { (c[0], c[1], c[2]) };
        subpixel_offset(cm, c0, cp)
    }
}

/// Dense disparities of image `a` against `b` (`sign` −1: `a` is the left
/// image and matches at `u − d`; +1: `a` is the right image).
pub fn dense(a: &Descriptors, b: &Descriptors, support: &[SupportPoint], sign: i32, p: &ElasParams) -> Dense {
    let (w, h) = (a.width, a.height);
    // Support points in `a`'s coordinates.
    let pts: Vec<(f64, f64, f64)> = support
        .iter()
        .map(|s| (if sign < 0 { s.u } else { s.u - s.d } as f64, s.v as f64, s.d as f64))
        .filter(|q| q.0 >= 0.0)
        .collect();
    let mut out = vec![NONE; w * h];
    if pts.len() < 3 {
        return Dense { disp: out, sign, width: w };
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
            row[u] = best_d as f32;
        }
    });
    Dense { disp: out, sign, width: w }
}

/// Sub-pixel offset of a matching-cost minimum from its costs at `d − 1`,
/// `d`, `d + 1`: the vertex of the symmetric V through them (equiangular
/// fit, the unbiased one for the piecewise-linear cost curves a sum of
/// absolute differences gives; Shimizu and Okutomi 2005), in `(−0.5, 0.5)`.
/// `None` unless `d` is a strict minimum of the three.
#[inline]
pub fn subpixel_offset(cm: i32, c0: i32, cp: i32) -> Option<f32> {
    if cm.min(cp) <= c0 {
        return None;
    }
    Some((cm - cp) as f32 / (2 * (cm.max(cp) - c0)) as f32)
}

#[cfg(test)]
mod tests {
    use super::subpixel_offset;

    #[test]
    fn equiangular_fit_recovers_the_vertex_of_a_v() {
        for t in [-0.45f32, -0.3, -0.1, 0.0, 0.2, 0.4] {
            for slope in [3.0f32, 40.0] {
                let c = |x: f32| (slope * (x - t).abs() + 7.0).round() as i32;
                let o = subpixel_offset(c(-1.0), c(0.0), c(1.0)).unwrap();
                assert!((o - t).abs() < 0.5 / slope + 1e-6, "t {t}, slope {slope}: {o}");
            }
        }
        // No strict minimum at the integer: no offset.
        assert_eq!(subpixel_offset(5, 5, 9), None);
        assert_eq!(subpixel_offset(9, 5, 4), None);
    }
}
