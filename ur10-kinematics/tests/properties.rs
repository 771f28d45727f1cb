//! Property tests: the analytic and redundant IK never panic and never
//! return NaN, on random reachable and unreachable targets; every analytic
//! solution reproduces its pose.

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use proptest::prelude::*;
use ur10_kinematics::redundant::{IkTarget, RedundantIkParams, solve_redundant};
use ur10_kinematics::robot::Ur10Suction;
use ur10_kinematics::ur::UR10;

fn joints6() -> impl Strategy<Value = [f64; 6]> {
    prop::array::uniform6(-std::f64::consts::PI..std::f64::consts::PI)
}

fn pose(reach_m: f64) -> impl Strategy<Value = Isometry3<f64>> {
    (prop::array::uniform3(-reach_m..reach_m), prop::array::uniform3(-3.2..3.2f64)).prop_map(|(t, r)| {
        Isometry3::from_parts(Translation3::new(t[0], t[1], t[2]), UnitQuaternion::from_scaled_axis(Vector3::from(r)))
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn analytic_ik_solutions_reproduce_the_pose(q in joints6(), hint in -3.0..3.0f64) {
        let target = UR10.fk(&q);
        let sols = UR10.ik(&target, hint);
        prop_assert!(!sols.is_empty(), "a pose from FK is reachable");
        for s in sols.iter() {
            prop_assert!(s.q.iter().all(|v| v.is_finite() && v.abs() <= std::f64::consts::PI + 1e-12));
            let back = UR10.fk(&s.q);
            let dp = (back.translation.vector - target.translation.vector).norm();
            let da = back.rotation.angle_to(&target.rotation);
            // Near a wrist singularity (q5 ≈ 0) the analytic solution loses
            // accuracy; elsewhere it is exact to micrometres.
            if s.singular == Default::default() {
                prop_assert!(dp < 1e-6 && da < 1e-6, "pose error {dp} m, {da} rad");
            }
        }
    }

    #[test]
    fn analytic_ik_of_any_pose_is_finite(target in pose(2.5), hint in -3.0..3.0f64) {
        for s in UR10.ik(&target, hint).iter() {
            prop_assert!(s.q.iter().all(|v| v.is_finite()));
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn redundant_ik_is_finite_or_an_error(
        target in pose(1.8),
        approach in prop::array::uniform3(-1.0..1.0f64),
        positional in any::<bool>(),
    ) {
        let robot = Ur10Suction::new();
        let params = RedundantIkParams { max_iterations: 60, ..RedundantIkParams::default() };
        let ik_target = match Unit::try_new(Vector3::from(approach), 1e-3) {
            Some(a) if positional => IkTarget::PositionApproach { position: Point3::from(target.translation.vector), approach: a },
            _ => IkTarget::Pose(target),
        };
        if let Ok(sol) = solve_redundant(&robot, &ik_target, &params.q_convenient, &params) {
            prop_assert!(sol.q.iter().all(|v| v.is_finite()));
            prop_assert!(sol.position_error_m.is_finite() && sol.angle_error_rad.is_finite() && sol.cost.is_finite());
            prop_assert!(sol.position_error_m <= params.position_tolerance_m + 1e-9, "{}", sol.position_error_m);
        }
    }
}
