//! Redundant IK on reachable targets inside the shelf workspace.

use nalgebra::{Point3, Unit, Vector3};
use ur10_kinematics::KinematicsError;
use ur10_kinematics::collision::KivaShelf;
use ur10_kinematics::redundant::{IkTarget, RedundantIkParams, solve_redundant};
use ur10_kinematics::robot::Ur10Suction;
use ur10_kinematics::sampling::shelf_targets;

#[test]
fn shelf_targets_are_solved_within_limits() {
    let robot = Ur10Suction::new();
    let shelf = KivaShelf::new(&KivaShelf::default_placement()).unwrap();
    let targets = shelf_targets(&robot, &shelf, 1000, 11);
    assert_eq!(targets.len(), 1000);
    let params = RedundantIkParams::default();
    let mut ok = 0;
    for t in &targets {
        assert!(shelf.bin(t.bin).unwrap().contains(&Point3::from(t.pose.translation.vector), 0.0));
        if let Ok(s) = solve_redundant(&robot, &IkTarget::Pose(t.pose), &params.q_convenient, &params) {
            assert!(robot.within_limits(&s.q));
            let reached = robot.fk(&s.q);
            assert!(
                (reached.translation.vector - t.pose.translation.vector).norm() <= params.position_tolerance_m + 1e-12
            );
            assert!(reached.rotation.angle_to(&t.pose.rotation) <= params.angle_tolerance_rad + 1e-12);
            ok += 1;
        }
    }
    assert!(ok as f64 / targets.len() as f64 >= 0.995, "success {ok}/1000");
}

#[test]
fn approach_only_targets_leave_roll_free() {
    let robot = Ur10Suction::new();
    let shelf = KivaShelf::new(&KivaShelf::default_placement()).unwrap();
    let params = RedundantIkParams::default();
    for t in shelf_targets(&robot, &shelf, 200, 5) {
        let approach = Unit::new_normalize(t.pose.rotation * Vector3::z());
        let target = IkTarget::PositionApproach { position: Point3::from(t.pose.translation.vector), approach };
        let s = solve_redundant(&robot, &target, &params.q_convenient, &params).expect("reachable");
        let reached = robot.fk(&s.q);
        assert!((reached.translation.vector - t.pose.translation.vector).norm() <= 1e-4);
        assert!((reached.rotation * Vector3::z()).angle(&approach) <= 1e-3);
    }
}

#[test]
fn plain_sdls_converges_from_a_nearby_seed() {
    let robot = Ur10Suction::new();
    let shelf = KivaShelf::new(&KivaShelf::default_placement()).unwrap();
    let params = RedundantIkParams { analytic_init: false, ..Default::default() };
    let mut ok = 0;
    let targets = shelf_targets(&robot, &shelf, 100, 9);
    for t in &targets {
        // Seed: the witness perturbed by 0.05 rad / 1 cm.
        let mut seed = t.witness;
        for (j, v) in seed.iter_mut().enumerate() {
            *v += if j == 6 { -0.01 } else { 0.05 };
        }
        let seed = seed.map(|v| v.clamp(-6.0, 6.0));
        let mut seed = seed;
        seed[6] = seed[6].clamp(0.0, 0.36);
        seed[7] = seed[7].clamp(0.0, std::f64::consts::FRAC_PI_2);
        ok += solve_redundant(&robot, &IkTarget::Pose(t.pose), &seed, &params).is_ok() as usize;
    }
    assert!(ok >= 95, "{ok}/100");
}

#[test]
fn bad_targets_are_errors() {
    let robot = Ur10Suction::new();
    let params = RedundantIkParams::default();
    let far = IkTarget::Pose(nalgebra::Isometry3::translation(5.0, 0.0, 0.0));
    assert!(matches!(
        solve_redundant(&robot, &far, &params.q_convenient, &params),
        Err(KinematicsError::Unreachable { .. })
    ));
    let nan = IkTarget::Pose(nalgebra::Isometry3::translation(f64::NAN, 0.0, 0.0));
    assert!(matches!(solve_redundant(&robot, &nan, &params.q_convenient, &params), Err(KinematicsError::NonFinite(_))));
    let mut seed = params.q_convenient;
    seed[0] = f64::NAN;
    let ok = IkTarget::Pose(robot.fk(&params.q_convenient));
    assert!(matches!(solve_redundant(&robot, &ok, &seed, &params), Err(KinematicsError::NonFinite(_))));
}
