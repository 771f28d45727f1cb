//! HHA encoding of depth (Gupta et al., ECCV 2014): horizontal disparity,
//! height above ground, and angle with gravity, as an 8-bit 3-channel image
//! (R, G, B = disparity, height, angle).
//!
//! - [`hha_gupta`]: a faithful port of the reference (`saveHHA.m`): depth
//!   in cm; least-squares normals with R = 3; gravity estimated from the
//!   R = 10 normals (start `y = [0 1 0]`, passes with 45° then 15°, 5
//!   iterations each: floor normals `|n·y| > cos t`, wall normals
//!   `|n·y| < sin t`, new `y` = eigenvector of `NW NWᵀ − NF NFᵀ` with the
//!   smallest eigenvalue); height above the lowest point (−130 cm if that
//!   is above −90 cm); disparity `31000 / max(Z_cm, 100)`; angle in degrees
//!   `+ 128 − 90`, NaN angles → 180; rounded and saturated to u8.
//! - [`hha_known_gravity`]: for a calibrated robot that knows gravity and
//!   the floor height from its kinematics (the robot's released encoding):
//!   `255·0.2 / max(z, 0.2)`, `255/0.4 · (z_world − floor)`,
//!   `128 + (acos(n_z) − π/2)·180/π`.

use nalgebra::{Isometry3, Matrix3, Point2, Vector3};
use rayon::prelude::*;

use crate::camera::CameraIntrinsics;
use crate::error::{Result, RgbdError};
use crate::image::{DepthImage, RgbImage};
use crate::normals::normals_least_squares;
use crate::transform::check_isometry;

/// MATLAB `uint8`: round half away from zero, saturate; NaN → 0.
fn to_u8(v: f64) -> u8 {
    if v.is_nan() { 0 } else { v.round().clamp(0.0, 255.0) as u8 }
}

/// Gravity direction from normals (Gupta's `getYDir`): the camera-frame
/// direction `y` (pointing down) that makes floor normals parallel and wall
/// normals perpendicular to it.
pub fn estimate_gravity(normals: &[Option<Vector3<f64>>]) -> Vector3<f64> {
    let mut y = Vector3::new(0.0, 1.0, 0.0);
    for (thresh_deg, iters) in [(45.0f64, 5), (15.0, 5)] {
        let (c, s) = (thresh_deg.to_radians().cos(), thresh_deg.to_radians().sin());
        for _ in 0..iters {
            let mut a = Matrix3::zeros();
            for n in normals.iter().flatten() {
                let sim = y.dot(n).abs();
                if sim > c {
                    a -= n * n.transpose();
                } else if sim < s {
                    a += n * n.transpose();
                }
            }
            let e = a.symmetric_eigen();
            let k = e.eigenvalues.imin();
            let v = e.eigenvectors.column(k).into_owned();
            let sign = y.dot(&v).signum();
            y = v * if sign == 0.0 { 1.0 } else { sign };
        }
    }
    y
}

/// Rotation taking `yi` to `yf` (Rodrigues), identity for angles ≤ 0.1°
/// (Gupta's `getRMatrix`).
fn rotation_between(yi: Vector3<f64>, yf: Vector3<f64>) -> Matrix3<f64> {
    let (yi, yf) = (yi.normalize(), yf.normalize());
    let ax = yi.cross(&yf);
    let phi_deg = yi.dot(&yf).clamp(-1.0, 1.0).acos().to_degrees();
    if phi_deg.abs() <= 0.1 || ax.norm() < 1e-15 {
        return Matrix3::identity();
    }
    let ax = ax.normalize();
    let phi = phi_deg.to_radians();
    let s = Matrix3::new(0.0, -ax.z, ax.y, ax.z, 0.0, -ax.x, -ax.y, ax.x, 0.0);
    Matrix3::identity() + s * phi.sin() + s * s * (1.0 - phi.cos())
}

/// Gupta et al.'s HHA of a depth image (metres), faithful to the reference
/// implementation. `raw` (optional) gives the missing-data mask: pixels
/// where it is 0 are left out of the normal fits.
///
/// # Errors
/// [`RgbdError::SizeMismatch`] for inconsistent sizes.
pub fn hha_gupta(depth: &DepthImage, raw: Option<&DepthImage>, cam: &CameraIntrinsics) -> Result<RgbImage> {
    depth.check_size(cam.width(), cam.height(), "depth vs intrinsics")?;
    let (w, h) = (depth.width() as usize, depth.height() as usize);
    let missing: Vec<bool> = match raw {
        Some(r) => {
            r.check_size(depth.width(), depth.height(), "raw depth vs depth")?;
            r.as_slice().iter().map(|&z| z <= 0.0).collect()
        }
        None => vec![false; w * h],
    };
    let (n1, n2) = rayon::join(
        || normals_least_squares(depth, cam, 3, Some(&missing), 1),
        || normals_least_squares(depth, cam, 10, Some(&missing), 1),
    );
    let (n1, n2) = (n1?, n2?);
    let y = estimate_gravity(&n2.normals);
    let rt = rotation_between(Vector3::new(0.0, 1.0, 0.0), y).transpose();
    // Points in cm for every pixel (missing depth gives the origin, as in
    // the reference).
    let pts: Vec<Vector3<f64>> = depth
        .as_slice()
        .par_iter()
        .enumerate()
        .map(|(i, &z)| cam.back_project(Point2::new((i % w) as f64, (i / w) as f64), z as f64 * 100.0).coords)
        .collect();
    let heights: Vec<f64> = pts.par_iter().map(|p| -(rt * p).y).collect();
    let mut y_min = heights.iter().copied().fold(f64::INFINITY, f64::min);
    if y_min > -90.0 {
        y_min = -130.0;
    }
    let data: Vec<u8> = (0..w * h)
        .into_par_iter()
        .flat_map_iter(|i| {
            // The reference's normals point away from the camera.
            let angle = n1.normals[i].map_or(f64::NAN, |n| (-n).dot(&y).clamp(-1.0, 1.0).acos().to_degrees());
            let angle = if angle.is_nan() { 180.0 } else { angle };
            let disparity = 31000.0 / pts[i].z.max(100.0);
            [to_u8(disparity), to_u8(heights[i] - y_min), to_u8(angle + 128.0 - 90.0)]
        })
        .collect();
    RgbImage::from_vec(w as u32, h as u32, data)
}

/// HHA with known gravity (world z up) and floor height, as used on the
/// robot: disparity `255·0.2 / max(z, 0.2)`, height
/// `255/0.4 · (z_world − floor_z_m)`, angle `128 + (acos(n_z) − π/2)·180/π`
/// with the camera-facing normal in the world frame (invalid normals give
/// angle 0).
///
/// # Errors
/// [`RgbdError::SizeMismatch`], [`RgbdError::NonFinite`] for a NaN pose or
/// floor height.
pub fn hha_known_gravity(
    depth: &DepthImage,
    cam: &CameraIntrinsics,
    world_from_camera: &Isometry3<f64>,
    floor_z_m: f64,
) -> Result<RgbImage> {
    depth.check_size(cam.width(), cam.height(), "depth vs intrinsics")?;
    check_isometry(world_from_camera, "world_from_camera")?;
    if !floor_z_m.is_finite() {
        return Err(RgbdError::NonFinite { what: "floor height".into() });
    }
    let (w, h) = (depth.width() as usize, depth.height() as usize);
    let normals = normals_least_squares(depth, cam, 3, None, 5)?;
    let mut data = Vec::with_capacity(3 * w * h);
    for (i, &z) in depth.as_slice().iter().enumerate() {
        if z <= 0.0 {
            data.extend([0, 0, 0]);
            continue;
        }
        let p = world_from_camera * cam.back_project(Point2::new((i % w) as f64, (i / w) as f64), z as f64);
        let disparity = 255.0 * 0.2 / (z as f64).max(0.2);
        let height = 255.0 / 0.4 * (p.z - floor_z_m);
        let angle = normals.normals[i].map_or(0.0, |n| {
            let nz = (world_from_camera.rotation * n).z.clamp(-1.0, 1.0);
            128.0 + (nz.acos() - std::f64::consts::FRAC_PI_2).to_degrees()
        });
        data.extend([to_u8(disparity), to_u8(height), to_u8(angle)]);
    }
    RgbImage::from_vec(w as u32, h as u32, data)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gravity_of_a_floor_and_wall_scene() {
        // Camera looking at a floor (normal −y in the camera frame, i.e. up)
        // and a wall (normal −z), slightly rolled.
        let roll = nalgebra::Rotation3::from_euler_angles(0.0, 0.0, 0.1);
        let mut normals = Vec::new();
        for _ in 0..500 {
            normals.push(Some(roll * Vector3::new(0.0, -1.0, 0.0)));
            normals.push(Some(roll * Vector3::new(0.0, 0.0, -1.0)));
        }
        let y = estimate_gravity(&normals);
        assert!((y - roll * Vector3::new(0.0, 1.0, 0.0)).norm() < 1e-9, "{y}");
    }

    #[test]
    fn gupta_encoding_is_the_same_at_any_thread_count() {
        // A tilted floor with a box on it and a hole: every branch of the encoding.
        let cam = CameraIntrinsics::new(200.0, 200.0, 63.5, 47.5, 128, 96).unwrap();
        let depth = DepthImage::from_fn(128, 96, |u, v| match (u, v) {
            (40..=70, 30..=60) => 0.9,
            (100..=110, 10..=20) => 0.0,
            _ => 1.2 + 0.004 * v as f32,
        });
        let on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| hha_gupta(&depth, Some(&depth), &cam).unwrap())
        };
        let serial = on(1);
        assert_eq!(on(3), serial);
        assert_ne!(serial.pixel(50, 40), serial.pixel(20, 80), "box and floor encode differently");
    }

    #[test]
    fn known_gravity_encoding_of_a_floor() {
        // Camera 1 m above a floor looking straight down.
        let cam = CameraIntrinsics::new(300.0, 300.0, 31.5, 23.5, 64, 48).unwrap();
        let world_from_camera = Isometry3::from_parts(
            nalgebra::Translation3::new(0.0, 0.0, 1.0),
            nalgebra::UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0),
        );
        let depth = DepthImage::from_fn(64, 48, |_, _| 1.0);
        let hha = hha_known_gravity(&depth, &cam, &world_from_camera, 0.0).unwrap();
        let px = hha.pixel(32, 24).unwrap();
        // disparity 255·0.2/1 = 51; height 0; floor normal up → 128 − 90 = 38.
        assert_eq!(px, [51, 0, 38]);
        assert!(hha_known_gravity(&depth, &cam, &world_from_camera, f64::NAN).is_err());
    }
}
