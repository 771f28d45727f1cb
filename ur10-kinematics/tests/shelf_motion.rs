//! Keyframe motions into every shelf bin, checked for collisions.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use ur10_kinematics::KinematicsError;
use ur10_kinematics::collision::{Collision, CollisionScene, KivaShelf, RobotCollisionModel};
use ur10_kinematics::motion::{Keyframe, Motion, check_trajectory, plan_motion};
use ur10_kinematics::redundant::{IkTarget, RedundantIkParams, solve_redundant};
use ur10_kinematics::robot::Ur10Suction;

/// TCP pose with the cup pointing into the shelf (+x).
fn front_pose(p: Point3<f64>) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(p.coords),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2),
    )
}

fn setup() -> (Ur10Suction, KivaShelf, RobotCollisionModel, RedundantIkParams) {
    let robot = Ur10Suction::new();
    let shelf = KivaShelf::new(&KivaShelf::default_placement()).unwrap();
    let model = RobotCollisionModel::new(&robot, 0.005).unwrap();
    // Front approach: keep the rotary finger joint straight.
    let mut params = RedundantIkParams::default();
    params.fixed_joints[7] = true;
    params.q_convenient[7] = 0.0;
    (robot, shelf, model, params)
}

#[test]
fn reaches_into_all_twelve_bins_and_out_without_collision() {
    let (robot, shelf, model, params) = setup();
    assert_eq!(shelf.bins.len(), 12);
    let mut keyframes = Vec::new();
    let first = shelf.bin('E').unwrap();
    let pre = |b: &ur10_kinematics::collision::ShelfBin| {
        front_pose(b.base_from_bin * Point3::new(-0.10, 0.0, 0.5 * b.size_m.z))
    };
    let start = solve_redundant(&robot, &IkTarget::Pose(pre(first)), &params.q_convenient, &params).unwrap().q;
    assert!(model.check(&robot, &start, &shelf.scene).unwrap().is_empty(), "start pose collides");
    for bin in &shelf.bins {
        let inside = front_pose(bin.base_from_bin * Point3::new(0.25, 0.0, 0.5 * bin.size_m.z));
        keyframes.push(Keyframe::cartesian(&format!("pre_{}", bin.name), &pre(bin)));
        keyframes.push(Keyframe::cartesian(&format!("in_{}", bin.name), &inside));
        keyframes.push(Keyframe::cartesian(&format!("out_{}", bin.name), &pre(bin)));
    }
    let motion = Motion { name: "all_bins".into(), keyframes };
    let traj = plan_motion(&robot, &motion, &start, 50.0, &params).unwrap();
    assert!(traj.duration() > 10.0, "{}", traj.duration());
    // Every "in" keyframe was reached: the TCP was inside its bin.
    for (k, bin) in shelf.bins.iter().enumerate() {
        let idx = 3 * k + 1;
        let last = traj.keyframe.iter().rposition(|&i| i == idx).unwrap();
        let tcp = Point3::from(robot.fk(&traj.positions[last]).translation.vector);
        assert!(bin.contains(&tcp, 0.05), "bin {} not entered: {tcp}", bin.name);
    }
    for q in &traj.positions {
        assert!(robot.within_limits(q));
    }
    let hit = check_trajectory(&robot, &model, &shelf.scene, &traj).unwrap();
    assert!(hit.is_none(), "collision: {hit:?}");
}

#[test]
fn blocked_motion_reports_colliding_links() {
    let (robot, shelf, model, params) = setup();
    let bin = shelf.bin('B').unwrap();
    let pre = front_pose(bin.base_from_bin * Point3::new(-0.10, 0.0, 0.5 * bin.size_m.z));
    let start = solve_redundant(&robot, &IkTarget::Pose(pre), &params.q_convenient, &params).unwrap().q;
    // Straight into the shelf at the height of the slab between rows 1 and 2.
    let slab = front_pose(bin.base_from_bin * Point3::new(0.2, 0.0, -0.006));
    let motion = Motion { name: "blocked".into(), keyframes: vec![Keyframe::cartesian("into_slab", &slab)] };
    let traj = plan_motion(&robot, &motion, &start, 50.0, &params).unwrap();
    let hit = check_trajectory(&robot, &model, &shelf.scene, &traj).unwrap().expect("must collide");
    assert_eq!(hit.keyframe, 0);
    let links: Vec<&str> = hit
        .collisions
        .iter()
        .filter_map(|c| match c {
            Collision::Environment { link, obstacle } if obstacle.starts_with("shelf/") => Some(link.as_str()),
            _ => None,
        })
        .collect();
    assert!(links.iter().any(|l| l.starts_with("suc_")), "{:?}", hit.collisions);
}

#[test]
fn unfollowable_segment_names_its_keyframe() {
    let (robot, _, _, params) = setup();
    let start = params.q_convenient;
    let far = Isometry3::translation(4.0, 0.0, 0.5);
    let motion = Motion {
        name: "too_far".into(),
        keyframes: vec![Keyframe::joints("home", start), Keyframe::cartesian("beyond_reach", &far)],
    };
    match plan_motion(&robot, &motion, &start, 50.0, &params) {
        Err(KinematicsError::Motion { keyframe, index, .. }) => {
            assert_eq!((keyframe.as_str(), index), ("beyond_reach", 1))
        }
        other => panic!("{other:?}"),
    }
    let mut bad = start;
    bad[6] = 1.0;
    let motion = Motion { name: "limits".into(), keyframes: vec![Keyframe::joints("out_of_limits", bad)] };
    assert!(matches!(
        plan_motion(&robot, &motion, &start, 50.0, &params),
        Err(KinematicsError::Motion { index: 0, .. })
    ));
}

#[test]
fn self_collision_and_trimesh_obstacles() {
    let (robot, _, model, params) = setup();
    // Folding the elbow fully brings the forearm onto the upper arm / base.
    let mut folded = params.q_convenient;
    folded[2] = 3.1;
    let c = model.check(&robot, &folded, &CollisionScene::new()).unwrap();
    assert!(c.iter().any(|c| matches!(c, Collision::SelfCollision { .. })), "{c:?}");
    assert!(model.check(&robot, &params.q_convenient, &CollisionScene::new()).unwrap().is_empty());
    // A triangle wall right at the TCP.
    let tcp = robot.fk(&params.q_convenient).translation.vector;
    let mut scene = CollisionScene::new();
    let v = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(y, z)| Point3::new(tcp.x, tcp.y + y, tcp.z + z));
    scene.add_trimesh("wall", &v, &[[0, 1, 2], [0, 2, 3]]).unwrap();
    assert!(!model.check(&robot, &params.q_convenient, &scene).unwrap().is_empty());
    assert!(scene.add_trimesh("bad", &v, &[[0, 1, 9]]).is_err());
}

#[test]
fn shipped_motion_file_plans_without_collision() {
    let (robot, shelf, model, params) = setup();
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/motions/reach_bin_e.yaml");
    let motion = Motion::read(path).unwrap();
    assert_eq!(motion.keyframes.len(), 3);
    let ur10_kinematics::motion::KeyframeTarget::Cartesian(c) = motion.keyframes[0].target else { panic!() };
    let pre =
        Isometry3::from_parts(Translation3::new(c[0], c[1], c[2]), UnitQuaternion::from_euler_angles(c[3], c[4], c[5]));
    let start = solve_redundant(&robot, &IkTarget::Pose(pre), &params.q_convenient, &params).unwrap().q;
    let traj = plan_motion(&robot, &motion, &start, 100.0, &params).unwrap();
    let tcp = Point3::from(
        robot.fk(&traj.positions[traj.keyframe.iter().rposition(|&k| k == 1).unwrap()]).translation.vector,
    );
    assert!(shelf.bin('E').unwrap().contains(&tcp, 0.05), "{tcp}");
    assert!(check_trajectory(&robot, &model, &shelf.scene, &traj).unwrap().is_none());
    assert!(matches!(Motion::read("/nonexistent/motion.yaml"), Err(KinematicsError::Io { .. })));
}
