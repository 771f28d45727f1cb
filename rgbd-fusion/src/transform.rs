//! Rigid transforms between camera frames.
//!
//! Extrinsics are [`nalgebra::Isometry3<f64>`] values named
//! `target_from_source`: `color_from_depth * p_depth = p_color`.

use nalgebra::{Isometry3, Matrix3, Matrix4, Rotation3, Translation3, UnitQuaternion};

use crate::error::{Result, RgbdError};

/// Largest deviation of `RᵀR` from identity (and of `det R` from 1) that
/// [`isometry_from_matrix`] accepts. Calibration files print rotations to
/// 6–9 significant digits, so exact orthonormality cannot be demanded.
pub const ROTATION_TOLERANCE: f64 = 1e-4;

/// Converts a homogeneous 4×4 rigid transform into an isometry.
///
/// The rotation block is re-orthonormalised (nearest rotation) after
/// checking that it is within [`ROTATION_TOLERANCE`] of a rotation.
///
/// # Errors
/// [`RgbdError::NonFinite`] for NaN/inf entries, [`RgbdError::NotRigid`] if
/// the bottom row is not `[0 0 0 1]` or the 3×3 block is not a rotation.
pub fn isometry_from_matrix(m: &Matrix4<f64>, what: &str) -> Result<Isometry3<f64>> {
    if m.iter().any(|v| !v.is_finite()) {
        return Err(RgbdError::NonFinite { what: what.into() });
    }
    let bottom = [m[(3, 0)], m[(3, 1)], m[(3, 2)], m[(3, 3)] - 1.0];
    if bottom.iter().any(|v| v.abs() > 1e-9) {
        return Err(RgbdError::NotRigid { what: what.into(), reason: "bottom row is not [0 0 0 1]".into() });
    }
    let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
    let ortho_err = (r.transpose() * r - Matrix3::identity()).abs().max();
    let det = r.determinant();
    if ortho_err > ROTATION_TOLERANCE || (det - 1.0).abs() > ROTATION_TOLERANCE {
        return Err(RgbdError::NotRigid {
            what: what.into(),
            reason: format!("rotation block is not orthonormal (|RᵀR − I| = {ortho_err:.2e}, det = {det:.6})"),
        });
    }
    let rot = Rotation3::from_matrix_eps(&r, 1e-15, 100, Rotation3::identity());
    Ok(Isometry3::from_parts(
        Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]),
        UnitQuaternion::from_rotation_matrix(&rot),
    ))
}

/// True when every translation and quaternion component of an isometry is
/// finite: the one finiteness rule for poses in the perception crates.
pub fn isometry_is_finite(iso: &Isometry3<f64>) -> bool {
    iso.translation.vector.iter().chain(iso.rotation.coords.iter()).all(|v| v.is_finite())
}

/// An isometry as parry3d's pose type (f32; the quaternion renormalised
/// after rounding), the one conversion at the parry3d boundary for the
/// perception crates (feature `parry`).
#[cfg(feature = "parry")]
pub fn to_parry_pose(iso: &Isometry3<f64>) -> parry3d::math::Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.coords;
    parry3d::math::Pose::from_parts(
        parry3d::math::Vector::new(t.x as f32, t.y as f32, t.z as f32),
        parry3d::math::Rotation::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32).normalize(),
    )
}

/// Checks that an isometry has only finite components
/// ([`isometry_is_finite`]).
///
/// # Errors
/// [`RgbdError::NonFinite`] naming `what`.
pub fn check_isometry(iso: &Isometry3<f64>, what: &str) -> Result<()> {
    if isometry_is_finite(iso) { Ok(()) } else { Err(RgbdError::NonFinite { what: what.into() }) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn matrix_round_trip() {
        let iso = Isometry3::new(Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.3, -0.1, 0.7));
        let m = iso.to_homogeneous();
        let back = isometry_from_matrix(&m, "t").unwrap();
        assert!((back.to_homogeneous() - m).abs().max() < 1e-12);
    }

    #[test]
    fn rejects_non_rigid_and_nan() {
        let mut m = Matrix4::identity();
        m[(0, 0)] = 2.0;
        assert!(matches!(isometry_from_matrix(&m, "t"), Err(RgbdError::NotRigid { .. })));
        let mut m = Matrix4::identity();
        m[(3, 0)] = 1.0;
        assert!(matches!(isometry_from_matrix(&m, "t"), Err(RgbdError::NotRigid { .. })));
        let mut m = Matrix4::identity();
        m[(1, 3)] = f64::NAN;
        assert!(matches!(isometry_from_matrix(&m, "t"), Err(RgbdError::NonFinite { .. })));
        // A reflection is not a rotation.
        let m = Matrix4::from_diagonal(&nalgebra::Vector4::new(1.0, 1.0, -1.0, 1.0));
        assert!(isometry_from_matrix(&m, "t").is_err());
        let mut iso = Isometry3::identity();
        iso.translation.vector.x = f64::INFINITY;
        assert!(check_isometry(&iso, "t").is_err());
    }
}
