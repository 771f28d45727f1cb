//! Fitting a container's recorded pose to the depth it was seen in.
//!
//! Recorded container poses are often a few centimetres off (the shared
//! real APC 2016 bin puts its objects 2–3 cm below the bin floor), and a
//! floor that is too high blocks every grasp on a flat object lying on it:
//! the cup's swept volume then cuts the floor box. The floor itself is a
//! poor witness (the APC bins' metal floor mirrors the objects, so its
//! points scatter centimetres below it): the objects are used instead,
//! since none of them can lie below the floor.

use nalgebra::{Isometry3, Point2, Translation3};
use rgbd_fusion::metrics::percentile;
use rgbd_fusion::transform::isometry_is_finite;
use rgbd_fusion::{CameraIntrinsics, DepthImage};

use crate::error::{GraspError, Result};
use crate::select::Container;

/// Share of the lowest object points ignored as noise.
const FLOOR_QUANTILE: f64 = 0.02;
/// Footprint inset from the walls, m (points on the walls are left out).
const FOOTPRINT_INSET_M: f64 = 0.02;
/// Fewest object points in the footprint for a fit.
const MIN_FLOOR_POINTS: usize = 200;

/// The container lowered along its own z axis until no object lies
/// below its floor: `objects` marks the pixels of objects (any object,
/// e.g. the segmentation's non-background pixels; `> 0.5`), and the
/// floor goes down to the 2 % lowest of their points (seen by a camera
/// at `world_from_camera`) inside its footprint (inset 2 cm) and lower
/// half, by at most `max_shift_m`. It never moves up (objects may be
/// stacked). The shift is returned too (≤ 0). Fewer than 200 object
/// points in the footprint leave the container as it is.
///
/// # Errors
/// [`GraspError::SizeMismatch`] when the intrinsics or the mask do not
/// fit the depth image; [`GraspError::NonFinite`] for a NaN pose or
/// shift limit.
pub fn floor_under_objects(
    container: &Container,
    depth: &DepthImage,
    objects: &[f32],
    intrinsics: &CameraIntrinsics,
    world_from_camera: &Isometry3<f64>,
    max_shift_m: f64,
) -> Result<(Container, f64)> {
    if objects.len() != depth.width() as usize * depth.height() as usize {
        return Err(GraspError::SizeMismatch(format!(
            "object mask of {} values for a {}×{} depth image",
            objects.len(),
            depth.width(),
            depth.height()
        )));
    }
    if (intrinsics.width(), intrinsics.height()) != (depth.width(), depth.height()) {
        return Err(GraspError::SizeMismatch(format!(
            "intrinsics {}×{} for a {}×{} depth image",
            intrinsics.width(),
            intrinsics.height(),
            depth.width(),
            depth.height()
        )));
    }
    if !isometry_is_finite(world_from_camera)
        || !isometry_is_finite(&container.world_from_container)
        || !max_shift_m.is_finite()
    {
        return Err(GraspError::NonFinite("container pose, camera pose or shift limit".into()));
    }
    let container_from_camera = container.world_from_container.inverse() * world_from_camera;
    let (hx, hy) = (0.5 * container.size_m.x - FOOTPRINT_INSET_M, 0.5 * container.size_m.y - FOOTPRINT_INSET_M);
    let mut z: Vec<f64> = Vec::new();
    for v in 0..depth.height() {
        for u in 0..depth.width() {
            let d = depth.get(u, v).unwrap_or(0.0);
            if !(d.is_finite() && d > 0.0) || objects[(v * depth.width() + u) as usize] <= 0.5 {
                continue;
            }
            let p =
                container_from_camera * intrinsics.back_project(Point2::new(f64::from(u), f64::from(v)), f64::from(d));
            if p.x.abs() <= hx && p.y.abs() <= hy && p.z < 0.5 * container.size_m.z {
                z.push(p.z);
            }
        }
    }
    if z.len() < MIN_FLOOR_POINTS {
        return Ok((*container, 0.0));
    }
    let shift = percentile(&mut z, FLOOR_QUANTILE).clamp(-max_shift_m.abs(), 0.0);
    let moved = container.world_from_container * Translation3::new(0.0, 0.0, shift);
    Ok((Container { world_from_container: moved, ..*container }, shift))
}

#[cfg(test)]
mod tests {
    use nalgebra::{UnitQuaternion, Vector3};

    use super::*;

    /// A camera 0.6 m above a tote floor at z = 0, looking straight down.
    fn view(floor_z: f32) -> (DepthImage, CameraIntrinsics, Isometry3<f64>) {
        let cam = CameraIntrinsics::new(60.0, 60.0, 39.5, 29.5, 80, 60).unwrap();
        let depth = DepthImage::from_vec(80, 60, vec![0.6 - floor_z; 80 * 60]).unwrap();
        let down = UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0);
        (depth, cam, Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.6), down))
    }

    #[test]
    fn the_floor_goes_down_to_the_lowest_objects_within_the_limit() {
        let tote = Container {
            world_from_container: Isometry3::identity(),
            size_m: Vector3::new(0.4, 0.3, 0.2),
            open_side: crate::select::OpenSide::Top,
        };
        let (depth, cam, pose) = view(-0.025);
        let all = vec![1.0; 80 * 60];
        let (fitted, shift) = floor_under_objects(&tote, &depth, &all, &cam, &pose, 0.05).unwrap();
        assert!((shift + 0.025).abs() < 1e-4, "{shift}");
        assert!((fitted.world_from_container.translation.z + 0.025).abs() < 1e-4);
        let (_, clamped) = floor_under_objects(&tote, &depth, &all, &cam, &pose, 0.01).unwrap();
        assert!((clamped + 0.01).abs() < 1e-9);
        // Objects above the floor never raise it.
        let (high, _, _) = view(0.03);
        assert_eq!(floor_under_objects(&tote, &high, &all, &cam, &pose, 0.05).unwrap().1, 0.0);
        // Points that are not objects (a mirroring floor) are not witnesses.
        let none = vec![0.0; 80 * 60];
        assert_eq!(floor_under_objects(&tote, &depth, &none, &cam, &pose, 0.05).unwrap().1, 0.0);
        let wrong = CameraIntrinsics::new(30.0, 30.0, 19.5, 14.5, 40, 30).unwrap();
        let e = floor_under_objects(&tote, &depth, &all, &wrong, &pose, 0.05);
        assert!(matches!(e, Err(GraspError::SizeMismatch(_))));
        let e = floor_under_objects(&tote, &depth, &all[1..], &cam, &pose, 0.05);
        assert!(matches!(e, Err(GraspError::SizeMismatch(_))));
        let e = floor_under_objects(&tote, &depth, &all, &cam, &pose, f64::NAN);
        assert!(matches!(e, Err(GraspError::NonFinite(_))));
    }
}
