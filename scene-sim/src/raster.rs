//! A z-buffered triangle rasteriser with perspective-correct attributes,
//! parallel over bands of rows (rayon).
//!
//! Pixel convention as in `rgbd-fusion`: the centre of pixel `(i, j)` is at
//! `(i, j)`; a pixel is covered when its centre lies inside the projected
//! triangle (inclusive edges, so meshes have no cracks).

use nalgebra::{Isometry3, Point3, Vector3};
use rayon::prelude::*;
use rgbd_fusion::CameraIntrinsics;

use crate::mesh::Mesh;

/// Near clipping distance, m.
pub const NEAR_M: f32 = 0.05;

/// What each pixel sees.
#[derive(Debug, Clone)]
pub struct GBuffer {
    /// Width.
    pub width: usize,
    /// Height.
    pub height: usize,
    /// Camera z of the visible surface, m (0 = nothing).
    pub depth: Vec<f32>,
    /// Index of the visible drawable (`u32::MAX` = nothing).
    pub drawable: Vec<u32>,
    /// Visible surface point in the camera frame.
    pub point: Vec<Point3<f32>>,
    /// Interpolated unit normal in the camera frame.
    pub normal: Vec<Vector3<f32>>,
    /// Interpolated texture coordinates.
    pub uv: Vec<[f32; 2]>,
}

/// A mesh to draw and its pose.
pub struct Drawable<'a> {
    /// The mesh.
    pub mesh: &'a Mesh,
    /// Object (or world, for static parts) to camera.
    pub camera_from_mesh: Isometry3<f64>,
}

struct Tri {
    /// Camera-space vertices, normals, uvs.
    p: [Point3<f32>; 3],
    n: [Vector3<f32>; 3],
    uv: [[f32; 2]; 3],
    drawable: u32,
    /// Screen bounds (pixel rows).
    y0: i32,
    y1: i32,
}

/// A camera-space vertex: position, normal, texture coordinates.
type Vertex = (Point3<f32>, Vector3<f32>, [f32; 2]);

/// Clips a camera-space triangle against z = NEAR (Sutherland–Hodgman).
fn clip_near(v: [Vertex; 3]) -> Vec<[Vertex; 3]> {
    let inside = |p: &Point3<f32>| p.z >= NEAR_M;
    if v.iter().all(|(p, _, _)| inside(p)) {
        return vec![v];
    }
    if v.iter().all(|(p, _, _)| !inside(p)) {
        return vec![];
    }
    let mut poly = Vec::with_capacity(4);
    for i in 0..3 {
        let (a, b) = (v[i], v[(i + 1) % 3]);
        if inside(&a.0) {
            poly.push(a);
        }
        if inside(&a.0) != inside(&b.0) {
            let t = (NEAR_M - a.0.z) / (b.0.z - a.0.z);
            let p = a.0 + (b.0 - a.0) * t;
            let n = a.1 + (b.1 - a.1) * t;
            let uv = [a.2[0] + (b.2[0] - a.2[0]) * t, a.2[1] + (b.2[1] - a.2[1]) * t];
            poly.push((p, n, uv));
        }
    }
    (1..poly.len() - 1).map(|i| [poly[0], poly[i], poly[i + 1]]).collect()
}

/// Every drawable's triangles in camera coordinates, clipped at the near
/// plane, with the image rows each covers (triangles covering none are
/// dropped).
fn camera_triangles(cam: &CameraIntrinsics, drawables: &[Drawable<'_>]) -> Vec<Tri> {
    let h = cam.height() as usize;
    let (fy, cy) = (cam.fy() as f32, cam.cy() as f32);
    let mut tris = Vec::new();
    for (di, d) in drawables.iter().enumerate() {
        let iso = d.camera_from_mesh.cast::<f32>();
        let verts: Vec<Point3<f32>> = d.mesh.positions.iter().map(|p| iso * p).collect();
        let norms: Vec<Vector3<f32>> = d.mesh.normals.iter().map(|n| iso.rotation * n).collect();
        for t in &d.mesh.triangles {
            let v = t.map(|i| (verts[i as usize], norms[i as usize], d.mesh.uvs[i as usize]));
            for c in clip_near(v) {
                let ys = c.map(|(p, _, _)| fy * p.y / p.z + cy);
                let (lo, hi) = (
                    ys.iter().copied().fold(f32::INFINITY, f32::min),
                    ys.iter().copied().fold(f32::NEG_INFINITY, f32::max),
                );
                let (y0, y1) = (lo.ceil().max(0.0) as i32, hi.floor().min(h as f32 - 1.0) as i32);
                if y1 < y0 {
                    continue;
                }
                tris.push(Tri {
                    p: c.map(|x| x.0),
                    n: c.map(|x| x.1),
                    uv: c.map(|x| x.2),
                    drawable: di as u32,
                    y0,
                    y1,
                });
            }
        }
    }
    tris
}

/// Rasterises `drawables` for a pinhole camera (distortion is ignored:
/// render with undistorted intrinsics).
pub fn rasterize(cam: &CameraIntrinsics, drawables: &[Drawable<'_>]) -> GBuffer {
    let (w, h) = (cam.width() as usize, cam.height() as usize);
    let (fx, fy, cx, cy) = (cam.fx() as f32, cam.fy() as f32, cam.cx() as f32, cam.cy() as f32);
    let tris = camera_triangles(cam, drawables);
    const BAND: usize = 16;
    let bands = h.div_ceil(BAND);
    let mut depth = vec![0.0f32; w * h];
    let mut drawable = vec![u32::MAX; w * h];
    let mut point = vec![Point3::origin(); w * h];
    let mut normal = vec![Vector3::zeros(); w * h];
    let mut uv = vec![[0.0f32; 2]; w * h];
    // Bin triangles by band.
    let mut binned: Vec<Vec<u32>> = vec![Vec::new(); bands];
    for (i, t) in tris.iter().enumerate() {
        for b in (t.y0 as usize / BAND)..=(t.y1 as usize / BAND) {
            binned[b].push(i as u32);
        }
    }
    depth
        .par_chunks_mut(BAND * w)
        .zip(drawable.par_chunks_mut(BAND * w))
        .zip(point.par_chunks_mut(BAND * w))
        .zip(normal.par_chunks_mut(BAND * w))
        .zip(uv.par_chunks_mut(BAND * w))
        .enumerate()
        .for_each(|(band, ((((depth, drawable), point), normal), uv))| {
            let row0 = band * BAND;
            let rows = depth.len() / w;
            let mut inv_z = vec![0.0f32; rows * w];
            for &ti in &binned[band] {
                let t = &tris[ti as usize];
                let s: [(f32, f32); 3] = t.p.map(|p| (fx * p.x / p.z + cx, fy * p.y / p.z + cy));
                let area = (s[1].0 - s[0].0) * (s[2].1 - s[0].1) - (s[1].1 - s[0].1) * (s[2].0 - s[0].0);
                if area.abs() < 1e-12 {
                    continue;
                }
                let inv_area = 1.0 / area;
                let xs = [s[0].0, s[1].0, s[2].0];
                let x0 = xs.iter().copied().fold(f32::INFINITY, f32::min).ceil().max(0.0) as i32;
                let x1 = xs.iter().copied().fold(f32::NEG_INFINITY, f32::max).floor().min(w as f32 - 1.0) as i32;
                let ya = t.y0.max(row0 as i32);
                let yb = t.y1.min((row0 + rows) as i32 - 1);
                let iz = t.p.map(|p| 1.0 / p.z);
                for y in ya..=yb {
                    let py = y as f32;
                    for x in x0..=x1 {
                        let px = x as f32;
                        let e0 = ((s[2].0 - s[1].0) * (py - s[1].1) - (s[2].1 - s[1].1) * (px - s[1].0)) * inv_area;
                        let e1 = ((s[0].0 - s[2].0) * (py - s[2].1) - (s[0].1 - s[2].1) * (px - s[2].0)) * inv_area;
                        let e2 = 1.0 - e0 - e1;
                        if e0 < 0.0 || e1 < 0.0 || e2 < 0.0 {
                            continue;
                        }
                        let izp = e0 * iz[0] + e1 * iz[1] + e2 * iz[2];
                        let li = (y as usize - row0) * w + x as usize;
                        if izp <= inv_z[li] {
                            continue;
                        }
                        inv_z[li] = izp;
                        // Perspective-correct barycentrics.
                        let b = [e0 * iz[0] / izp, e1 * iz[1] / izp, e2 * iz[2] / izp];
                        let z = 1.0 / izp;
                        // Exact point on the ray through the pixel centre.
                        point[li] = Point3::new((px - cx) / fx * z, (py - cy) / fy * z, z);
                        depth[li] = z;
                        drawable[li] = t.drawable;
                        normal[li] =
                            (t.n[0] * b[0] + t.n[1] * b[1] + t.n[2] * b[2]).try_normalize(1e-9).unwrap_or(Vector3::z());
                        uv[li] = [0, 1].map(|k| t.uv[0][k] * b[0] + t.uv[1][k] * b[1] + t.uv[2][k] * b[2]);
                    }
                }
            }
        });
    GBuffer { width: w, height: h, depth, drawable, point, normal, uv }
}

/// Number of pixels a single mesh covers when drawn alone (for visible
/// fractions), and its pixel bounding box `[x0, y0, x1, y1]` (inclusive).
/// Only coverage is computed (no depth), on a bitmap of the mesh's
/// projected bounds.
pub fn coverage_alone(cam: &CameraIntrinsics, d: &Drawable<'_>) -> (usize, Option<[u32; 4]>) {
    let (w, h) = (cam.width() as i32, cam.height() as i32);
    let (fx, fy, cx, cy) = (cam.fx() as f32, cam.fy() as f32, cam.cx() as f32, cam.cy() as f32);
    let iso = d.camera_from_mesh.cast::<f32>();
    let verts: Vec<Point3<f32>> = d.mesh.positions.iter().map(|p| iso * p).collect();
    let mut tris: Vec<[(f32, f32); 3]> = Vec::new();
    for t in &d.mesh.triangles {
        let v = t.map(|i| (verts[i as usize], Vector3::zeros(), [0.0, 0.0]));
        for c in clip_near(v) {
            tris.push(c.map(|(p, _, _)| (fx * p.x / p.z + cx, fy * p.y / p.z + cy)));
        }
    }
    let (mut bx0, mut by0, mut bx1, mut by1) = (i32::MAX, i32::MAX, i32::MIN, i32::MIN);
    for t in &tris {
        for &(x, y) in t {
            bx0 = bx0.min(x.ceil() as i32);
            by0 = by0.min(y.ceil() as i32);
            bx1 = bx1.max(x.floor() as i32);
            by1 = by1.max(y.floor() as i32);
        }
    }
    let (bx0, by0, bx1, by1) = (bx0.max(0), by0.max(0), bx1.min(w - 1), by1.min(h - 1));
    if bx1 < bx0 || by1 < by0 {
        return (0, None);
    }
    let bw = (bx1 - bx0 + 1) as usize;
    let mut mask = vec![false; bw * (by1 - by0 + 1) as usize];
    for s in &tris {
        let area = (s[1].0 - s[0].0) * (s[2].1 - s[0].1) - (s[1].1 - s[0].1) * (s[2].0 - s[0].0);
        if area.abs() < 1e-12 {
            continue;
        }
        let inv = 1.0 / area;
        let x0 = s.iter().map(|p| p.0).fold(f32::INFINITY, f32::min).ceil().max(bx0 as f32) as i32;
        let x1 = s.iter().map(|p| p.0).fold(f32::NEG_INFINITY, f32::max).floor().min(bx1 as f32) as i32;
        let y0 = s.iter().map(|p| p.1).fold(f32::INFINITY, f32::min).ceil().max(by0 as f32) as i32;
        let y1 = s.iter().map(|p| p.1).fold(f32::NEG_INFINITY, f32::max).floor().min(by1 as f32) as i32;
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (px, py) = (x as f32, y as f32);
                let e0 = ((s[2].0 - s[1].0) * (py - s[1].1) - (s[2].1 - s[1].1) * (px - s[1].0)) * inv;
                let e1 = ((s[0].0 - s[2].0) * (py - s[2].1) - (s[0].1 - s[2].1) * (px - s[2].0)) * inv;
                if e0 >= 0.0 && e1 >= 0.0 && 1.0 - e0 - e1 >= 0.0 {
                    mask[(y - by0) as usize * bw + (x - bx0) as usize] = true;
                }
            }
        }
    }
    let mut n = 0;
    let mut bb: Option<[u32; 4]> = None;
    for (i, &m) in mask.iter().enumerate() {
        if m {
            n += 1;
            let (x, y) = ((i % bw) as u32 + bx0 as u32, (i / bw) as u32 + by0 as u32);
            bb = Some(match bb {
                None => [x, y, x, y],
                Some(b) => [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)],
            });
        }
    }
    (n, bb)
}
