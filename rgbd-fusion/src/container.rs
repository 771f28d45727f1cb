//! The container objects lie in — a shelf bin, a tote, a table — as one type
//! shared by the scene generator (`scene-sim`) and the grasp selector
//! (`grasp-select`).

use nalgebra::{Isometry3, Point3, Vector3};

use crate::error::{Result, RgbdError};
use crate::transform::isometry_is_finite;

/// Which face of a [`Container`] is open.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OpenSide {
    /// The `−x` face: a shelf bin, open towards the robot; `+x` points into
    /// the bin.
    Front,
    /// The `+z` face: a tote or a table top.
    Top,
}

/// A box in world coordinates: origin at the centre of its floor, z up;
/// `size_m` is the inner size along the container's x, y, z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Container {
    /// Pose of the container frame.
    pub world_from_container: Isometry3<f64>,
    /// Inner size (x, y, z), m.
    pub size_m: Vector3<f64>,
    /// The open face.
    pub open_side: OpenSide,
}

impl Container {
    /// A shelf bin (open at its `−x` face).
    pub fn shelf_bin(world_from_container: Isometry3<f64>, size_m: Vector3<f64>) -> Self {
        Container { world_from_container, size_m, open_side: OpenSide::Front }
    }

    /// A tote (open at the top).
    pub fn tote(world_from_container: Isometry3<f64>, size_m: Vector3<f64>) -> Self {
        Container { world_from_container, size_m, open_side: OpenSide::Top }
    }

    /// True for a container open at the front (a shelf bin).
    pub fn is_shelf_bin(&self) -> bool {
        self.open_side == OpenSide::Front
    }

    /// Checks the pose is finite and every size is finite and positive.
    ///
    /// # Errors
    /// [`RgbdError::NonFinite`] for a NaN or infinite pose or size,
    /// [`RgbdError::InvalidArgument`] for a size that is not positive.
    pub fn check(&self) -> Result<()> {
        if !isometry_is_finite(&self.world_from_container) || !self.size_m.iter().all(|v| v.is_finite()) {
            return Err(RgbdError::NonFinite { what: "container pose or size".into() });
        }
        if self.size_m.iter().any(|&v| v <= 0.0) {
            return Err(RgbdError::InvalidArgument(format!(
                "container size {:?} m: every side must be positive",
                self.size_m.as_slice()
            )));
        }
        Ok(())
    }

    /// True when a world point lies inside the box, grown by `margin_m` on
    /// every side (negative shrinks).
    pub fn contains(&self, world_point: &Point3<f64>, margin_m: f64) -> bool {
        let p = self.world_from_container.inverse_transform_point(world_point);
        let s = self.size_m;
        p.x.abs() <= 0.5 * s.x + margin_m
            && p.y.abs() <= 0.5 * s.y + margin_m
            && p.z >= -margin_m
            && p.z <= s.z + margin_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inside_outside_and_checks() {
        let c = Container::tote(Isometry3::translation(1.0, 0.0, 0.5), Vector3::new(0.6, 0.4, 0.2));
        assert!(c.contains(&Point3::new(1.0, 0.0, 0.6), 0.0));
        assert!(c.contains(&Point3::new(1.29, 0.19, 0.51), 0.0));
        assert!(!c.contains(&Point3::new(1.31, 0.0, 0.6), 0.0));
        assert!(c.contains(&Point3::new(1.31, 0.0, 0.6), 0.02));
        assert!(!c.contains(&Point3::new(1.0, 0.0, 0.49), 0.0));
        assert!(!c.contains(&Point3::new(1.0, 0.0, 0.75), 0.0));
        assert!(!c.is_shelf_bin() && Container::shelf_bin(Isometry3::identity(), c.size_m).is_shelf_bin());
        assert!(c.check().is_ok());
        let flat = Container { size_m: Vector3::new(0.6, 0.0, 0.2), ..c };
        assert!(matches!(flat.check(), Err(RgbdError::InvalidArgument(_))));
        let nan = Container { size_m: Vector3::new(f64::NAN, 0.4, 0.2), ..c };
        assert!(matches!(nan.check(), Err(RgbdError::NonFinite { .. })));
    }
}
