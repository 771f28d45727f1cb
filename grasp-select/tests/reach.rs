//! The `ur10` reachability filter: candidates inside a Kiva shelf bin are
//! reached without collision and get joints whose TCP lies on the contact;
//! far or wall-crossing candidates are dropped; none reachable is a typed error.
#![cfg(feature = "ur10")]

use grasp_select::reach::{ReachFilter, filter_reachable};
use grasp_select::{GraspCandidate, GraspError, Heuristic, ScoreParts};
use nalgebra::{Isometry3, Point3, Unit, Vector3};
use ur10_kinematics::collision::{KivaShelf, RobotCollisionModel};
use ur10_kinematics::redundant::RedundantIkParams;
use ur10_kinematics::robot::Ur10Suction;

fn candidate(contact: Point3<f64>, approach: Vector3<f64>) -> GraspCandidate {
    bent(contact, approach, approach)
}

/// A candidate whose swept volume entered along `finger` (bent onto
/// `approach` by the rotary fingertip joint).
fn bent(contact: Point3<f64>, approach: Vector3<f64>, finger: Vector3<f64>) -> GraspCandidate {
    GraspCandidate {
        contact_world: contact,
        approach_world: Unit::new_normalize(approach),
        finger_axis_world: Unit::new_normalize(finger),
        heuristic: Heuristic::Center,
        score: 1.0,
        parts: ScoreParts {
            support: 1.0,
            plane_rms_m: 0.0,
            blocking_points: 0,
            hits_container: false,
            bend_rad: approach.angle(&finger),
            heuristic_rank: 0,
        },
        seals: true,
        clear: true,
    }
}

#[test]
fn reachable_candidates_keep_their_joints_and_others_are_dropped() {
    let robot = Ur10Suction::new();
    let shelf = KivaShelf::new(&KivaShelf::default_placement()).unwrap();
    let model = RobotCollisionModel::new(&robot, 0.005).unwrap();
    let mut ik = RedundantIkParams::default();
    ik.fixed_joints[7] = true;
    ik.q_convenient[7] = 0.0;
    let filter = ReachFilter {
        robot: &robot,
        collision: &model,
        scene: &shelf.scene,
        base_from_world: Isometry3::identity(),
        seed: ik.q_convenient,
        ik,
        follow_sweep: true,
    };
    let bin = shelf.bin('E').unwrap();
    let into_bin = bin.base_from_bin.rotation * Vector3::x();
    // A box face 25 cm inside bin E, approached straight into the shelf.
    let inside = candidate(bin.base_from_bin * Point3::new(0.25, 0.0, 0.5 * bin.size_m.z), into_bin);
    // 3 m away: out of reach.
    let far = candidate(Point3::new(3.0, 0.0, 1.0), into_bin);
    // From behind the shelf's back wall: the arm would have to pass through the shelf.
    let behind = candidate(bin.base_from_bin * Point3::new(0.25, 0.0, 0.5 * bin.size_m.z), -into_bin);
    let kept = filter_reachable(&[far, inside, behind], &filter).unwrap();
    assert_eq!(kept.len(), 1, "{kept:?}");
    assert_eq!(kept[0].candidate, inside);
    let tcp = robot.fk(&kept[0].q);
    assert!((Point3::from(tcp.translation.vector) - inside.contact_world).norm() < 1e-3);
    let z = tcp.rotation * Vector3::z();
    assert!(z.dot(&into_bin) > 0.999, "TCP axis {z:?}");
    assert!(model.check(&robot, &kept[0].q, &shelf.scene).unwrap().is_empty());

    assert!(matches!(filter_reachable(&[far, behind], &filter), Err(GraspError::Unreachable { candidates: 2 })));

    // A top grasp on a box 4 cm high in bin E: the cup points down, the
    // finger comes in horizontally through the opening (fingertip at 90°),
    // as the clearance check swept it.
    let top =
        bent(bin.base_from_bin * Point3::new(0.2, 0.0, 0.04), -(bin.base_from_bin.rotation * Vector3::z()), into_bin);
    let kept = filter_reachable(&[top], &filter).unwrap();
    let q = kept[0].q;
    assert!((q[7] - std::f64::consts::FRAC_PI_2).abs() < 1e-9, "fingertip joint {}", q[7]);
    let names: Vec<&str> = robot.chain().link_names().collect();
    let finger_link = names.iter().position(|n| *n == "suc_finger_link").unwrap();
    let finger_z = robot.chain().link_poses(&q).unwrap()[finger_link].rotation * Vector3::z();
    assert!(finger_z.dot(&into_bin) > 0.999, "finger axis {finger_z:?}");
    let tcp = robot.fk(&q);
    assert!((Point3::from(tcp.translation.vector) - top.contact_world).norm() < 1e-3);
    assert!(model.check(&robot, &q, &shelf.scene).unwrap().is_empty());
}
