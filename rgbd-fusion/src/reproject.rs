//! Reprojection of a depth image from one camera into another.
//!
//! Every valid source pixel is back-projected, moved with
//! `target_from_source`, projected into the target camera and **splatted
//! to the single target pixel containing the projection** (rounding
//! `floor(u + 0.5)`, see [`crate::camera`]); a z-buffer keeps the nearest
//! surface, so occluded background never overwrites foreground. The stored
//! value is the z coordinate in the *target* camera.
//!
//! When the target samples the scene more densely than the source (for
//! instance a colour camera with a longer focal length than the depth
//! camera), point splatting leaves one-pixel cracks, and background points
//! can show through cracks in a foreground surface. The optional crack
//! prefill (on by default) repairs exactly those: a pixel that is missing,
//! or lies far behind, is replaced by the mean of a pair of opposite
//! neighbours (left/right, up/down or a diagonal) that are both valid and
//! agree with each other. It never extends a surface past its border and
//! never fills a gap wider than one pixel.

use nalgebra::{Isometry3, Point2, Point3};

use crate::camera::CameraIntrinsics;
use crate::error::{Result, RgbdError};
use crate::image::DepthImage;
use crate::transform::check_isometry;

/// Options for [`reproject_depth`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReprojectOptions {
    /// Fill one-pixel cracks and see-through pixels (see module docs).
    pub prefill_cracks: bool,
    /// Two opposite neighbours "agree" when their depths differ by at most
    /// this fraction of their mean depth (default 0.02 = 2 %).
    pub crack_relative_tolerance: f32,
    /// A valid pixel counts as "seen through a crack" when it lies more than
    /// this fraction of the pair's mean depth behind both neighbours
    /// (default 0.05).
    pub see_through_relative_margin: f32,
}

impl Default for ReprojectOptions {
    fn default() -> Self {
        ReprojectOptions { prefill_cracks: true, crack_relative_tolerance: 0.02, see_through_relative_margin: 0.05 }
    }
}

impl ReprojectOptions {
    /// Plain z-buffered splatting, no crack prefill.
    pub fn splat_only() -> Self {
        ReprojectOptions { prefill_cracks: false, ..Self::default() }
    }
}

/// Reprojects `depth` (seen by camera `source`) into camera `target`.
///
/// `target_from_source` maps points from the source camera frame to the
/// target camera frame. The result has the target's size; pixels no source
/// point lands on are `0.0` (missing).
///
/// # Errors
/// [`RgbdError::SizeMismatch`] if `depth` is not the size of `source`,
/// [`RgbdError::NonFinite`] for a NaN/inf transform,
/// [`RgbdError::InvalidArgument`] for negative or NaN tolerances.
///
/// ```
/// use rgbd_fusion::{reproject_depth, CameraIntrinsics, DepthImage, ReprojectOptions};
/// use nalgebra::{Isometry3, Vector3};
/// let cam = CameraIntrinsics::new(100.0, 100.0, 31.5, 23.5, 64, 48)?;
/// let wall = DepthImage::from_fn(64, 48, |_, _| 2.0);
/// // A second camera 5 cm to the right sees the wall at the same depth.
/// let right_from_left = Isometry3::translation(-0.05, 0.0, 0.0);
/// let d = reproject_depth(&wall, &cam, &cam, &right_from_left, &ReprojectOptions::default())?;
/// assert_eq!(d.get(10, 10), Some(2.0));
/// assert_eq!(d.get(63, 10), None); // not seen by the left camera
/// # Ok::<(), rgbd_fusion::RgbdError>(())
/// ```
pub fn reproject_depth(
    depth: &DepthImage,
    source: &CameraIntrinsics,
    target: &CameraIntrinsics,
    target_from_source: &Isometry3<f64>,
    options: &ReprojectOptions,
) -> Result<DepthImage> {
    depth.check_size(source.width(), source.height(), "depth image vs source intrinsics")?;
    check_isometry(target_from_source, "target_from_source")?;
    for (name, v) in [
        ("crack_relative_tolerance", options.crack_relative_tolerance),
        ("see_through_relative_margin", options.see_through_relative_margin),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(RgbdError::InvalidArgument(format!("{name} must be finite and >= 0, got {v}")));
        }
    }
    let (tw, th) = (target.width() as usize, target.height() as usize);
    let mut zbuf = vec![f32::INFINITY; tw * th];
    splat(depth, source, target, target_from_source, &mut zbuf);
    for z in &mut zbuf {
        if !z.is_finite() {
            *z = 0.0;
        }
    }
    if options.prefill_cracks {
        zbuf = prefill_cracks(&zbuf, tw, th, options);
    }
    Ok(DepthImage::from_valid_vec(target.width(), target.height(), zbuf))
}

/// Z-buffered point splatting into `zbuf` (initialised to +inf).
fn splat(
    depth: &DepthImage,
    source: &CameraIntrinsics,
    target: &CameraIntrinsics,
    target_from_source: &Isometry3<f64>,
    zbuf: &mut [f32],
) {
    let (sw, tw) = (source.width() as usize, target.width() as usize);
    let rot = target_from_source.rotation.to_rotation_matrix();
    let r = rot.matrix();
    let t = target_from_source.translation.vector;
    // Ray of every source column for the distortion-free case: x = (u - cx)/fx.
    let undistorted = source.distortion().is_none();
    let col_x: Vec<f64> = (0..sw).map(|u| (u as f64 - source.cx()) / source.fx()).collect();
    for (v, row) in depth.as_slice().chunks_exact(sw).enumerate() {
        let ry = (v as f64 - source.cy()) / source.fy();
        for (u, &z) in row.iter().enumerate() {
            if z <= 0.0 {
                continue;
            }
            let z = z as f64;
            let p = if undistorted {
                Point3::new(col_x[u] * z, ry * z, z)
            } else {
                source.back_project(Point2::new(u as f64, v as f64), z)
            };
            let q = r * p.coords + t;
            let Some(uv) = target.project(&Point3::from(q)) else {
                continue;
            };
            if let Some((x, y)) = target.pixel_index(uv) {
                let idx = y as usize * tw + x as usize;
                let zq = q.z as f32;
                if zq < zbuf[idx] {
                    zbuf[idx] = zq;
                }
            }
        }
    }
}

/// One pass of crack / see-through repair (reads `src`, writes a copy).
fn prefill_cracks(src: &[f32], w: usize, h: usize, o: &ReprojectOptions) -> Vec<f32> {
    let mut out = src.to_vec();
    if w < 3 || h < 3 {
        return out;
    }
    for y in 1..h - 1 {
        let prev = &src[(y - 1) * w..y * w];
        let cur = &src[y * w..(y + 1) * w];
        let next = &src[(y + 1) * w..(y + 2) * w];
        let out_row = &mut out[y * w..(y + 1) * w];
        for x in 1..w - 1 {
            let c = cur[x];
            // Opposite-neighbour pairs: left/right, up/down, two diagonals.
            let pairs =
                [(cur[x - 1], cur[x + 1]), (prev[x], next[x]), (prev[x - 1], next[x + 1]), (prev[x + 1], next[x - 1])];
            if c > 0.0 {
                // Fast path: a valid pixel that is not far behind any pair
                // of neighbours stays (same test as below, without the
                // agreement check).
                let skip = pairs.iter().all(|&(a, b)| {
                    a <= 0.0 || b <= 0.0 || c - a.max(b) <= o.see_through_relative_margin * 0.5 * (a + b)
                });
                if skip {
                    continue;
                }
            }
            let mut best: Option<f32> = None;
            for (da, db) in pairs {
                if da <= 0.0 || db <= 0.0 {
                    continue;
                }
                let mean = 0.5 * (da + db);
                if (da - db).abs() > o.crack_relative_tolerance * mean {
                    continue;
                }
                let fill = c <= 0.0 || c - da.max(db) > o.see_through_relative_margin * mean;
                // Prefer the nearest surface when several pairs qualify.
                if fill && best.is_none_or(|bm| mean < bm) {
                    best = Some(mean);
                }
            }
            if let Some(m) = best {
                out_row[x] = m;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Unit, UnitQuaternion, Vector3};

    fn cam(w: u32, h: u32, f: f64) -> CameraIntrinsics {
        CameraIntrinsics::new(f, f, (w as f64 - 1.0) / 2.0, (h as f64 - 1.0) / 2.0, w, h).unwrap()
    }

    /// Depth image of the plane n·p = d seen by camera `c` (analytic).
    fn plane_depth(c: &CameraIntrinsics, n: Vector3<f64>, d: f64) -> DepthImage {
        DepthImage::from_fn(c.width(), c.height(), |x, y| {
            let r = c.ray(Point2::new(x as f64, y as f64)).unwrap();
            (d / n.dot(&r)) as f32
        })
    }

    #[test]
    fn slanted_plane_matches_analytic_depth() {
        let src = cam(160, 120, 140.0);
        let dst = CameraIntrinsics::new(180.0, 181.0, 82.0, 57.0, 170, 125).unwrap();
        let n = Vector3::new(0.2, -0.1, 1.0).normalize();
        let d = 1.1;
        let depth = plane_depth(&src, n, d);
        let dst_from_src = Isometry3::from_parts(
            nalgebra::Translation3::new(-0.03, 0.004, 0.01),
            UnitQuaternion::from_axis_angle(&Unit::new_normalize(Vector3::new(0.3, 1.0, 0.1)), 0.04),
        );
        let out = reproject_depth(&depth, &src, &dst, &dst_from_src, &ReprojectOptions::splat_only()).unwrap();
        // The plane in the target frame: n' = R n, d' = d + n'·t.
        let n2 = dst_from_src.rotation * n;
        let d2 = d + n2.dot(&dst_from_src.translation.vector);
        let mut checked = 0;
        for y in 0..dst.height() {
            for x in 0..dst.width() {
                if let Some(z) = out.get(x, y) {
                    // The splatted point lies on the plane but within half a
                    // pixel of the centre: compare with the plane at the
                    // exact projection by re-projecting the stored depth.
                    let r = dst.ray(Point2::new(x as f64, y as f64)).unwrap();
                    let z_centre = d2 / n2.dot(&r);
                    // Bound the depth change across half a pixel on this plane.
                    let slope = 0.5 * z_centre * z_centre * (n2.x.abs() / dst.fx() + n2.y.abs() / dst.fy()) / d2;
                    assert!(((z as f64) - z_centre).abs() <= slope + 1e-4, "({x},{y}) {z} vs {z_centre}");
                    checked += 1;
                }
            }
        }
        assert!(checked > 12_000, "{checked}");
    }

    #[test]
    fn plane_seen_slanted_by_rotated_source_is_exact_in_target() {
        // The plane z = 1.2 m of the target camera, observed by a source
        // camera that is rotated and translated (so it sees a slanted plane).
        let src = cam(160, 120, 140.0);
        let dst = CameraIntrinsics::new(150.0, 151.0, 75.2, 61.3, 150, 118).unwrap();
        let dst_from_src = Isometry3::from_parts(
            nalgebra::Translation3::new(0.025, -0.004, 0.03),
            UnitQuaternion::from_euler_angles(0.12, -0.2, 0.05),
        );
        let r = dst_from_src.rotation;
        let t = dst_from_src.translation.vector;
        let depth = DepthImage::from_fn(160, 120, |x, y| {
            let ray = src.ray(Point2::new(x as f64, y as f64)).unwrap();
            ((1.2 - t.z) / (r * ray).z) as f32
        });
        let out = reproject_depth(&depth, &src, &dst, &dst_from_src, &ReprojectOptions::splat_only()).unwrap();
        assert!(out.valid_count() > 10_000, "{}", out.valid_count());
        for &z in out.as_slice().iter().filter(|&&z| z > 0.0) {
            assert!((z - 1.2).abs() <= 1e-4, "{z}");
        }
    }

    #[test]
    fn pure_translation_fronto_parallel_plane_is_exact() {
        // A fronto-parallel plane under a translation by an integer number
        // of pixels: every target pixel receives the exact source sample.
        let c = cam(100, 80, 100.0);
        let depth = DepthImage::from_fn(100, 80, |_, _| 2.0);
        // 0.1 m * 100 px / 2 m = 5 px shift.
        let t = Isometry3::translation(0.1, 0.0, 0.0);
        let out = reproject_depth(&depth, &c, &c, &t, &ReprojectOptions::splat_only()).unwrap();
        for y in 0..80 {
            for x in 0..100 {
                let expected = if x >= 5 { Some(2.0) } else { None };
                assert_eq!(out.get(x, y), expected, "({x},{y})");
            }
        }
    }

    #[test]
    fn near_surface_wins_at_step_edge() {
        // Source: left half at 1 m (foreground), right half at 2 m.
        let c = cam(120, 60, 100.0);
        let depth = DepthImage::from_fn(120, 60, |x, _| if x < 60 { 1.0 } else { 2.0 });
        // Move the target camera left by 0.1 m: the foreground moves right
        // by 10 px and the background by 5 px, so the foreground covers
        // target columns that the background also projects to.
        let t = Isometry3::translation(0.1, 0.0, 0.0);
        for opts in [ReprojectOptions::splat_only(), ReprojectOptions::default()] {
            let out = reproject_depth(&depth, &c, &c, &t, &opts).unwrap();
            for y in 0..60 {
                // Foreground source columns 0..60 land on 10..70.
                for x in 10..70 {
                    assert_eq!(out.get(x, y), Some(1.0), "({x},{y}) must be foreground");
                }
                // Background columns 60..120 land on 65..125; visible from 70.
                for x in 70..120 {
                    assert_eq!(out.get(x, y), Some(2.0), "({x},{y})");
                }
                for x in 0..10 {
                    assert_eq!(out.get(x, y), None);
                }
            }
        }
    }

    #[test]
    fn disocclusion_stays_empty_and_cracks_are_filled() {
        // Background 2 m on the left, foreground 1 m on the right: moving the
        // camera left opens a disocclusion hole between them.
        let c = cam(120, 60, 100.0);
        let depth = DepthImage::from_fn(120, 60, |x, _| if x < 60 { 2.0 } else { 1.0 });
        let t = Isometry3::translation(0.1, 0.0, 0.0);
        let out = reproject_depth(&depth, &c, &c, &t, &ReprojectOptions::default()).unwrap();
        // Background 0..60 → 5..65, foreground 60..120 → 70..130.
        for y in 1..59 {
            for x in 66..70 {
                assert_eq!(out.get(x, y), None, "hole at ({x},{y}) must not be guessed");
            }
            assert_eq!(out.get(75, y), Some(1.0));
            assert_eq!(out.get(30, y), Some(2.0));
        }
        // Magnifying target (longer focal length) leaves cracks with plain
        // splatting; prefill closes them.
        let wide = cam(120, 60, 100.0);
        let tele = cam(120, 60, 130.0);
        let flat = DepthImage::from_fn(120, 60, |_, _| 1.5);
        let id = Isometry3::identity();
        let plain = reproject_depth(&flat, &wide, &tele, &id, &ReprojectOptions::splat_only()).unwrap();
        let filled = reproject_depth(&flat, &wide, &tele, &id, &ReprojectOptions::default()).unwrap();
        assert!(plain.valid_count() < 120 * 60 * 85 / 100, "{}", plain.valid_count());
        assert!(filled.valid_count() > 120 * 60 * 97 / 100, "{}", filled.valid_count());
        assert!(filled.as_slice().iter().all(|&z| z == 0.0 || (z - 1.5).abs() < 1e-6));
    }

    #[test]
    fn rejects_bad_input() {
        let c = cam(10, 10, 10.0);
        let d = DepthImage::zeros(10, 9);
        assert!(matches!(
            reproject_depth(&d, &c, &c, &Isometry3::identity(), &ReprojectOptions::default()),
            Err(RgbdError::SizeMismatch { .. })
        ));
        let d = DepthImage::zeros(10, 10);
        let t = Isometry3::translation(f64::NAN, 0.0, 0.0);
        assert!(matches!(
            reproject_depth(&d, &c, &c, &t, &ReprojectOptions::default()),
            Err(RgbdError::NonFinite { .. })
        ));
        let o = ReprojectOptions { crack_relative_tolerance: f32::NAN, ..Default::default() };
        assert!(reproject_depth(&d, &c, &c, &Isometry3::identity(), &o).is_err());
    }
}
