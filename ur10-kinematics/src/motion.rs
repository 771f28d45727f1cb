//! Keyframe motions: joint-space or Cartesian keyframes with velocity
//! limits, time-parameterised with trapezoidal velocity profiles and
//! sampled at a fixed rate. Cartesian segments interpolate the TCP pose
//! (linear position, slerp orientation) and solve the redundant IK at every
//! sample, seeded with the previous sample.
//!
//! Motion files are YAML:
//!
//! ```yaml
//! name: reach_bin_b
//! keyframes:
//!   - name: home
//!     joints: [0.0, -1.9, 1.9, 0.0, 1.5708, 0.0, 0.0, 0.0]
//!     joint_velocity: 1.0        # rad/s (m/s for the prismatic joint)
//!   - name: in_bin
//!     cartesian: [1.4, 0.0, 0.6, 0.0, 1.5708, 0.0]   # TCP x y z roll pitch yaw
//!     linear_velocity: 0.2       # m/s
//!     angular_velocity: 0.5      # rad/s
//! ```

use std::path::Path;

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

use crate::error::{KinematicsError, Result};
use crate::redundant::{IkTarget, RedundantIkParams, solve_redundant};
use crate::robot::{DOF, Joints, Ur10Suction};

/// The shipped example motion `motions/reach_bin_e.yaml`: into the centre
/// bin E of the Kiva shelf at [`crate::collision::KivaShelf::default_placement`]
/// and back out.
pub const REACH_BIN_E_YAML: &str = include_str!("../motions/reach_bin_e.yaml");

/// Where a keyframe goes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KeyframeTarget {
    /// All 8 joint values.
    Joints(Joints),
    /// TCP pose in `base_link`: `[x, y, z, roll, pitch, yaw]` (m, rad;
    /// fixed-axis roll-pitch-yaw as in URDF).
    Cartesian([f64; 6]),
}

fn default_joint_velocity() -> f64 {
    1.0
}
fn default_joint_acceleration() -> f64 {
    2.0
}
fn default_linear_velocity() -> f64 {
    0.2
}
fn default_linear_acceleration() -> f64 {
    0.5
}
fn default_angular_velocity() -> f64 {
    0.5
}
fn default_angular_acceleration() -> f64 {
    1.0
}

/// One keyframe and the limits of the segment that ends at it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Keyframe {
    /// Name used in error messages.
    pub name: String,
    /// Target (flattened in YAML: `joints:` or `cartesian:`).
    #[serde(flatten)]
    pub target: KeyframeTarget,
    /// Joint-space speed limit, rad/s (m/s prismatic).
    #[serde(default = "default_joint_velocity")]
    pub joint_velocity: f64,
    /// Joint-space acceleration limit.
    #[serde(default = "default_joint_acceleration")]
    pub joint_acceleration: f64,
    /// Cartesian TCP speed limit, m/s.
    #[serde(default = "default_linear_velocity")]
    pub linear_velocity: f64,
    /// Cartesian TCP acceleration limit, m/s².
    #[serde(default = "default_linear_acceleration")]
    pub linear_acceleration: f64,
    /// Cartesian angular speed limit, rad/s.
    #[serde(default = "default_angular_velocity")]
    pub angular_velocity: f64,
    /// Cartesian angular acceleration limit, rad/s².
    #[serde(default = "default_angular_acceleration")]
    pub angular_acceleration: f64,
}

impl Keyframe {
    /// A joint-space keyframe with default limits.
    pub fn joints(name: &str, q: Joints) -> Self {
        Self::with_target(name, KeyframeTarget::Joints(q))
    }

    /// A Cartesian keyframe for a TCP pose with default limits.
    pub fn cartesian(name: &str, base_from_tcp: &Isometry3<f64>) -> Self {
        let t = base_from_tcp.translation.vector;
        let (r, p, y) = base_from_tcp.rotation.euler_angles();
        Self::with_target(name, KeyframeTarget::Cartesian([t.x, t.y, t.z, r, p, y]))
    }

    fn with_target(name: &str, target: KeyframeTarget) -> Self {
        Keyframe {
            name: name.to_owned(),
            target,
            joint_velocity: default_joint_velocity(),
            joint_acceleration: default_joint_acceleration(),
            linear_velocity: default_linear_velocity(),
            linear_acceleration: default_linear_acceleration(),
            angular_velocity: default_angular_velocity(),
            angular_acceleration: default_angular_acceleration(),
        }
    }
}

/// A named list of keyframes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Motion {
    /// Motion name.
    pub name: String,
    /// Keyframes in order.
    pub keyframes: Vec<Keyframe>,
}

impl Motion {
    /// Parses a YAML motion.
    ///
    /// # Errors
    /// [`KinematicsError::MotionFile`] for malformed YAML or limits that are
    /// not finite and positive.
    pub fn from_yaml(text: &str) -> Result<Self> {
        let m: Motion = serde_yaml_ng::from_str(text).map_err(|e| KinematicsError::MotionFile(e.to_string()))?;
        m.validate()?;
        Ok(m)
    }

    /// Reads a YAML motion file.
    ///
    /// # Errors
    /// [`KinematicsError::Io`], or as [`from_yaml`](Self::from_yaml).
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text =
            std::fs::read_to_string(path).map_err(|e| KinematicsError::Io { path: path.to_owned(), source: e })?;
        Self::from_yaml(&text)
    }

    /// Serialises to YAML.
    pub fn to_yaml(&self) -> String {
        serde_yaml_ng::to_string(self).expect("plain data serialises")
    }

    fn validate(&self) -> Result<()> {
        for k in &self.keyframes {
            let limits = [
                k.joint_velocity,
                k.joint_acceleration,
                k.linear_velocity,
                k.linear_acceleration,
                k.angular_velocity,
                k.angular_acceleration,
            ];
            if !limits.iter().all(|v| v.is_finite() && *v > 0.0) {
                return Err(KinematicsError::MotionFile(format!(
                    "keyframe {:?}: limits must be finite and positive",
                    k.name
                )));
            }
            let values: &[f64] = match &k.target {
                KeyframeTarget::Joints(q) => q,
                KeyframeTarget::Cartesian(c) => c,
            };
            if !values.iter().all(|v| v.is_finite()) {
                return Err(KinematicsError::MotionFile(format!("keyframe {:?}: non-finite target", k.name)));
            }
        }
        Ok(())
    }
}

/// A sampled joint trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Sample times, s (first 0).
    pub times: Vec<f64>,
    /// Joint values per sample.
    pub positions: Vec<Joints>,
    /// Index of the keyframe each sample moves towards.
    pub keyframe: Vec<usize>,
}

impl Trajectory {
    /// Total duration, s.
    pub fn duration(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }
}

/// Duration of a trapezoidal (or triangular) profile over `dist`.
fn trapezoid_duration(dist: f64, v: f64, a: f64) -> f64 {
    if dist <= 0.0 {
        0.0
    } else if dist <= v * v / a {
        2.0 * (dist / a).sqrt()
    } else {
        dist / v + v / a
    }
}

/// Fraction of the distance covered at time `t` of a trapezoidal profile
/// with duration `total` and acceleration phase `t_acc` (symmetric).
fn trapezoid_fraction(t: f64, total: f64, t_acc: f64) -> f64 {
    if total <= 0.0 {
        return 1.0;
    }
    let t = t.clamp(0.0, total);
    let t_acc = t_acc.min(0.5 * total);
    // Normalised profile with peak speed v such that the area is 1.
    let v = 1.0 / (total - t_acc);
    let a = v / t_acc.max(1e-12);
    if t < t_acc {
        0.5 * a * t * t
    } else if t <= total - t_acc {
        0.5 * a * t_acc * t_acc + v * (t - t_acc)
    } else {
        let r = total - t;
        1.0 - 0.5 * a * r * r
    }
}

/// Acceleration time of the profile for `dist` with limits `v`, `a`.
fn trapezoid_accel_time(dist: f64, v: f64, a: f64) -> f64 {
    if dist <= v * v / a { (dist / a).sqrt() } else { v / a }
}

fn rpy_pose(c: &[f64; 6]) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(c[0], c[1], c[2]), UnitQuaternion::from_euler_angles(c[3], c[4], c[5]))
}

/// Time-parameterises and samples `motion` from `start` at `rate_hz`.
///
/// # Errors
/// [`KinematicsError::Motion`] naming the keyframe whose segment cannot be
/// followed (IK failure at a sample, a joint jump between samples, a joint
/// keyframe outside the limits); [`KinematicsError::InvalidArgument`] for a
/// bad rate; [`KinematicsError::NonFinite`] for a NaN start.
pub fn plan_motion(
    robot: &Ur10Suction,
    motion: &Motion,
    start: &Joints,
    rate_hz: f64,
    ik: &RedundantIkParams,
) -> Result<Trajectory> {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(KinematicsError::InvalidArgument(format!("sample rate {rate_hz} Hz")));
    }
    Ur10Suction::check_joints(start)?;
    motion.validate()?;
    let dt = 1.0 / rate_hz;
    let mut traj = Trajectory { times: vec![0.0], positions: vec![*start], keyframe: vec![0] };
    let mut q = *start;
    let mut t0 = 0.0;
    // Cartesian samples track the seed: no branch search, so no jumps.
    let follow = RedundantIkParams { analytic_init: false, ..ik.clone() };
    for (index, k) in motion.keyframes.iter().enumerate() {
        let fail = |reason: String| KinematicsError::Motion { keyframe: k.name.clone(), index, reason };
        match &k.target {
            KeyframeTarget::Joints(goal) => {
                if !robot.within_limits(goal) {
                    return Err(fail("joint target outside the joint limits".into()));
                }
                let dist = (0..DOF).map(|j| (goal[j] - q[j]).abs()).fold(0.0, f64::max);
                let total = trapezoid_duration(dist, k.joint_velocity, k.joint_acceleration);
                let t_acc = trapezoid_accel_time(dist, k.joint_velocity, k.joint_acceleration);
                let n = (total / dt).ceil() as usize;
                for i in 1..=n {
                    let t = (i as f64 * dt).min(total);
                    let s = trapezoid_fraction(t, total, t_acc);
                    let mut qi = q;
                    for j in 0..DOF {
                        qi[j] = q[j] + s * (goal[j] - q[j]);
                    }
                    traj.times.push(t0 + t);
                    traj.positions.push(qi);
                    traj.keyframe.push(index);
                }
                q = *goal;
                t0 += total;
            }
            KeyframeTarget::Cartesian(c) => {
                let from = robot.fk(&q);
                let to = rpy_pose(c);
                let dist = (to.translation.vector - from.translation.vector).norm();
                let angle = from.rotation.angle_to(&to.rotation);
                let tl = trapezoid_duration(dist, k.linear_velocity, k.linear_acceleration);
                let ta = trapezoid_duration(angle, k.angular_velocity, k.angular_acceleration);
                let (total, t_acc) = if tl >= ta {
                    (tl, trapezoid_accel_time(dist, k.linear_velocity, k.linear_acceleration))
                } else {
                    (ta, trapezoid_accel_time(angle, k.angular_velocity, k.angular_acceleration))
                };
                let n = (total / dt).ceil().max(1.0) as usize;
                // Joint steps larger than this between samples are jumps.
                let max_step = 0.35;
                for i in 1..=n {
                    let t = (i as f64 * dt).min(total);
                    let s = trapezoid_fraction(t, total, t_acc);
                    let pose = Isometry3::from_parts(
                        Translation3::from(from.translation.vector.lerp(&to.translation.vector, s)),
                        from.rotation.slerp(&to.rotation, s),
                    );
                    let sol = solve_redundant(robot, &IkTarget::Pose(pose), &q, &follow)
                        .or_else(|_| solve_redundant(robot, &IkTarget::Pose(pose), &q, ik))
                        .map_err(|e| fail(format!("IK fails at t = {:.3} s: {e}", t0 + t)))?;
                    let step = (0..DOF).map(|j| (sol.q[j] - q[j]).abs()).fold(0.0, f64::max);
                    if step > max_step {
                        return Err(fail(format!("joint jump of {step:.3} between samples at t = {:.3} s", t0 + t)));
                    }
                    q = sol.q;
                    traj.times.push(t0 + t);
                    traj.positions.push(q);
                    traj.keyframe.push(index);
                }
                t0 += total;
            }
        }
    }
    Ok(traj)
}

/// The first colliding sample of a trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryCollision {
    /// Sample index.
    pub sample: usize,
    /// Time of the sample, s.
    pub time: f64,
    /// Keyframe the sample moves towards.
    pub keyframe: usize,
    /// What collides.
    pub collisions: Vec<crate::collision::Collision>,
}

/// Checks every sample of `traj` for collisions; returns the first
/// colliding sample, or `None` if the whole trajectory is free.
///
/// # Errors
/// [`KinematicsError::NonFinite`] for NaN samples.
pub fn check_trajectory(
    robot: &Ur10Suction,
    model: &crate::collision::RobotCollisionModel,
    scene: &crate::collision::CollisionScene,
    traj: &Trajectory,
) -> Result<Option<TrajectoryCollision>> {
    for (i, q) in traj.positions.iter().enumerate() {
        let c = model.check(robot, q, scene)?;
        if !c.is_empty() {
            return Ok(Some(TrajectoryCollision {
                sample: i,
                time: traj.times[i],
                keyframe: traj.keyframe[i],
                collisions: c,
            }));
        }
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_profile_is_consistent() {
        for (d, v, a) in [(1.0, 0.5, 1.0), (0.1, 1.0, 1.0), (2.0, 1.0, 10.0)] {
            let total = trapezoid_duration(d, v, a);
            let ta = trapezoid_accel_time(d, v, a);
            assert!((trapezoid_fraction(total, total, ta) - 1.0).abs() < 1e-9);
            assert_eq!(trapezoid_fraction(0.0, total, ta), 0.0);
            assert!((trapezoid_fraction(0.5 * total, total, ta) - 0.5).abs() < 1e-9);
            // Peak speed never exceeds the limit.
            let peak = d / (total - ta);
            assert!(peak <= v + 1e-9, "{peak} > {v}");
        }
        assert_eq!(trapezoid_duration(0.0, 1.0, 1.0), 0.0);
    }

    #[test]
    fn yaml_round_trip_and_errors() {
        let text = "name: m\nkeyframes:\n  - name: a\n    joints: [0, -1.9, 1.9, 0, 1.5708, 0, 0, 0]\n  - name: b\n    cartesian: [1.0, 0.0, 0.5, 0.0, 1.5708, 0.0]\n    linear_velocity: 0.1\n";
        let m = Motion::from_yaml(text).unwrap();
        assert_eq!(m.keyframes.len(), 2);
        assert_eq!(m.keyframes[1].linear_velocity, 0.1);
        assert_eq!(m.keyframes[0].joint_velocity, 1.0);
        assert_eq!(Motion::from_yaml(&m.to_yaml()).unwrap(), m);
        assert!(Motion::from_yaml("name: m\nkeyframes:\n  - name: a\n    joints: [0, 1]\n").is_err());
        assert!(Motion::from_yaml(&text.replace("0.1", "-0.1")).is_err());
        assert!(Motion::from_yaml("keyframes: [").is_err());
    }
}
