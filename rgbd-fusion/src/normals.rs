//! Per-pixel surface normals from a depth image.
//!
//! - [`normals_least_squares`]: Gupta et al.'s least-squares plane fit over
//!   a `(2R+1)²` window in the inverse-depth formulation (the normals of
//!   the HHA encoding): for each window, solve
//!   `[x/z, y/z, 1] · n' = 1/z` in the least-squares sense.
//! - [`normals_covariance`]: the fast integral-image covariance method
//!   (normal = eigenvector of the smallest eigenvalue of the windowed
//!   point covariance).
//!
//! Both return, per pixel, a unit normal in the camera frame oriented
//! towards the camera (`n · p < 0`), or `None` where the window holds fewer
//! than `min_points` valid pixels or the fit is degenerate.

use nalgebra::{Matrix3, Point2, Vector3};
use rayon::prelude::*;

use crate::camera::CameraIntrinsics;
use crate::error::{Result, RgbdError};
use crate::image::DepthImage;

/// A normal map: one optional unit normal per pixel, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct NormalMap {
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
    /// Unit normals (camera frame, facing the camera), `None` = invalid.
    pub normals: Vec<Option<Vector3<f64>>>,
}

/// Zero-padded box sums of several channels over a `(2r+1)²` window
/// (summed-area tables, f64). `channels[k][i]` for pixel `i`.
pub(crate) fn box_sums(channels: &[Vec<f64>], w: usize, h: usize, r: usize) -> Vec<Vec<f64>> {
    channels
        .par_iter()
        .map(|c| {
            // Summed-area table with a zero border.
            let mut sat = vec![0.0f64; (w + 1) * (h + 1)];
            for y in 0..h {
                let mut row = 0.0;
                for x in 0..w {
                    row += c[y * w + x];
                    sat[(y + 1) * (w + 1) + x + 1] = sat[y * (w + 1) + x + 1] + row;
                }
            }
            let mut out = vec![0.0f64; w * h];
            for y in 0..h {
                let (y0, y1) = (y.saturating_sub(r), (y + r + 1).min(h));
                for x in 0..w {
                    let (x0, x1) = (x.saturating_sub(r), (x + r + 1).min(w));
                    out[y * w + x] = sat[y1 * (w + 1) + x1] - sat[y0 * (w + 1) + x1] - sat[y1 * (w + 1) + x0]
                        + sat[y0 * (w + 1) + x0];
                }
            }
            out
        })
        .collect()
}

/// Camera-frame points of every pixel (`None` where depth is missing or
/// masked as missing).
fn points(depth: &DepthImage, cam: &CameraIntrinsics, missing: Option<&[bool]>) -> Result<Vec<Option<Vector3<f64>>>> {
    depth.check_size(cam.width(), cam.height(), "depth image vs intrinsics")?;
    let w = depth.width() as usize;
    if let Some(m) = missing
        && m.len() != depth.as_slice().len()
    {
        return Err(RgbdError::BufferLength {
            what: "missing-data mask".into(),
            expected: depth.as_slice().len(),
            found: m.len(),
        });
    }
    Ok(depth
        .as_slice()
        .iter()
        .enumerate()
        .map(|(i, &z)| {
            let masked = missing.is_some_and(|m| m[i]);
            (z > 0.0 && !masked).then(|| cam.back_project(Point2::new((i % w) as f64, (i / w) as f64), z as f64).coords)
        })
        .collect())
}

/// Gupta et al.'s least-squares normals (inverse-depth plane fit) over a
/// `(2·radius+1)²` window. `missing` marks pixels to exclude (e.g. holes
/// of the raw sensor depth); `None` uses every pixel with depth.
///
/// # Errors
/// [`RgbdError::SizeMismatch`] / [`RgbdError::BufferLength`] for
/// inconsistent inputs.
pub fn normals_least_squares(
    depth: &DepthImage,
    cam: &CameraIntrinsics,
    radius: usize,
    missing: Option<&[bool]>,
    min_points: usize,
) -> Result<NormalMap> {
    let (w, h) = (depth.width() as usize, depth.height() as usize);
    let pts = points(depth, cam, missing)?;
    // Channels: AtA (xx, xy, x, yy, y, 1) and Atb (x/z, y/z, 1/z) with
    // x = X/Z, y = Y/Z.
    let mut ch = vec![vec![0.0f64; w * h]; 9];
    for (i, p) in pts.iter().enumerate() {
        if let Some(p) = p {
            let (x, y, iz) = (p.x / p.z, p.y / p.z, 1.0 / p.z);
            let v = [x * x, x * y, x, y * y, y, 1.0, x * iz, y * iz, iz];
            for k in 0..9 {
                ch[k][i] = v[k];
            }
        }
    }
    let s = box_sums(&ch, w, h, radius);
    let normals = (0..w * h)
        .into_par_iter()
        .map(|i| {
            if (s[5][i] as usize) < min_points {
                return None;
            }
            let a = Matrix3::new(s[0][i], s[1][i], s[2][i], s[1][i], s[3][i], s[4][i], s[2][i], s[4][i], s[5][i]);
            let b = Vector3::new(s[6][i], s[7][i], s[8][i]);
            let n = a.try_inverse()? * b;
            let n = n.try_normalize(1e-300)?;
            orient(n, &pts[i], depth, cam, i, w)
        })
        .collect();
    Ok(NormalMap { width: w as u32, height: h as u32, normals })
}

/// Orients a normal towards the camera (`n · p < 0`); uses the pixel's ray
/// when the pixel itself has no point.
fn orient(
    n: Vector3<f64>,
    p: &Option<Vector3<f64>>,
    _depth: &DepthImage,
    cam: &CameraIntrinsics,
    i: usize,
    w: usize,
) -> Option<Vector3<f64>> {
    let ray = match p {
        Some(p) => *p,
        None => cam.ray(Point2::new((i % w) as f64, (i / w) as f64))?,
    };
    Some(if n.dot(&ray) > 0.0 { -n } else { n })
}

/// Normals from the windowed covariance of the points (summed-area
/// tables): the eigenvector of the smallest eigenvalue.
///
/// # Errors
/// As [`normals_least_squares`].
pub fn normals_covariance(
    depth: &DepthImage,
    cam: &CameraIntrinsics,
    radius: usize,
    missing: Option<&[bool]>,
    min_points: usize,
) -> Result<NormalMap> {
    let (w, h) = (depth.width() as usize, depth.height() as usize);
    let pts = points(depth, cam, missing)?;
    let mut ch = vec![vec![0.0f64; w * h]; 10];
    for (i, p) in pts.iter().enumerate() {
        if let Some(p) = p {
            let v = [1.0, p.x, p.y, p.z, p.x * p.x, p.x * p.y, p.x * p.z, p.y * p.y, p.y * p.z, p.z * p.z];
            for k in 0..10 {
                ch[k][i] = v[k];
            }
        }
    }
    let s = box_sums(&ch, w, h, radius);
    let normals = (0..w * h)
        .into_par_iter()
        .map(|i| {
            let n = s[0][i];
            if (n as usize) < min_points.max(3) {
                return None;
            }
            let m = Vector3::new(s[1][i], s[2][i], s[3][i]) / n;
            let c = Matrix3::new(s[4][i], s[5][i], s[6][i], s[5][i], s[7][i], s[8][i], s[6][i], s[8][i], s[9][i]) / n
                - m * m.transpose();
            let e = c.symmetric_eigen();
            let k = e.eigenvalues.imin();
            let nrm = e.eigenvectors.column(k).into_owned().try_normalize(1e-300)?;
            orient(nrm, &pts[i], depth, cam, i, w)
        })
        .collect();
    Ok(NormalMap { width: w as u32, height: h as u32, normals })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> CameraIntrinsics {
        CameraIntrinsics::new(500.0, 500.0, 159.5, 119.5, 320, 240).unwrap()
    }

    fn median_angle_deg(map: &NormalMap, truth: impl Fn(usize) -> Option<Vector3<f64>>) -> f64 {
        let mut a: Vec<f64> = map
            .normals
            .iter()
            .enumerate()
            .filter_map(|(i, n)| Some(n.as_ref()?.angle(&truth(i)?).to_degrees()))
            .collect();
        assert!(a.len() > 1000);
        a.sort_by(f64::total_cmp);
        a[a.len() / 2]
    }

    #[test]
    fn plane_normals_are_analytic() {
        let c = cam();
        let n_true = Vector3::new(0.3, -0.2, -1.0).normalize();
        let d = 1.2;
        // Plane n·p = −d (facing the camera).
        let depth = DepthImage::from_fn(320, 240, |x, y| {
            let r = c.ray(Point2::new(x as f64, y as f64)).unwrap();
            (-d / n_true.dot(&r)) as f32
        });
        for map in [
            normals_least_squares(&depth, &c, 3, None, 5).unwrap(),
            normals_covariance(&depth, &c, 3, None, 5).unwrap(),
        ] {
            let med = median_angle_deg(&map, |_| Some(n_true));
            assert!(med < 0.1, "median {med}°");
        }
    }

    #[test]
    fn sphere_normals_are_analytic() {
        let c = cam();
        let centre = Vector3::new(0.05, -0.02, 1.0);
        let r = 0.3;
        let hit = |x: u32, y: u32| -> Option<Vector3<f64>> {
            let d = c.ray(Point2::new(x as f64, y as f64)).unwrap();
            let (a, b, cc) = (d.dot(&d), -2.0 * d.dot(&centre), centre.dot(&centre) - r * r);
            let disc = b * b - 4.0 * a * cc;
            (disc > 0.0).then(|| d * ((-b - disc.sqrt()) / (2.0 * a)))
        };
        let depth = DepthImage::from_fn(320, 240, |x, y| hit(x, y).map_or(0.0, |p| p.z as f32));
        for map in [
            normals_least_squares(&depth, &c, 3, None, 20).unwrap(),
            normals_covariance(&depth, &c, 3, None, 20).unwrap(),
        ] {
            let med =
                median_angle_deg(&map, |i| hit((i % 320) as u32, (i / 320) as u32).map(|p| (p - centre).normalize()));
            assert!(med < 1.0, "median {med}°");
        }
    }

    #[test]
    fn too_few_points_are_invalid_and_sizes_checked() {
        let c = cam();
        let mut depth = DepthImage::zeros(320, 240);
        depth.set(10, 10, 1.0).unwrap();
        let map = normals_least_squares(&depth, &c, 3, None, 5).unwrap();
        assert!(map.normals.iter().all(|n| n.is_none()));
        assert!(normals_covariance(&DepthImage::zeros(10, 10), &c, 3, None, 5).is_err());
        assert!(normals_least_squares(&depth, &c, 3, Some(&[false; 4]), 5).is_err());
    }
}
