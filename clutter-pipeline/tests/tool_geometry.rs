//! grasp-select's default tool geometry is the shipped end effector: the
//! suction finger and fingertip collision cylinders and the rotary
//! fingertip joint's range in ur10-kinematics' URDF.

use grasp_select::ToolGeometry;
use ur10_kinematics::robot::{CUP_M, Ur10Suction};

fn cylinder(robot: &urdf_rs::Robot, link: &str) -> (f64, f64) {
    let l = robot.links.iter().find(|l| l.name == link).unwrap_or_else(|| panic!("no link {link}"));
    match l.collision[0].geometry {
        urdf_rs::Geometry::Cylinder { radius, length } => (radius, length),
        ref other => panic!("{link}: {other:?}"),
    }
}

#[test]
fn default_tool_geometry_is_the_shipped_end_effector() {
    let robot = Ur10Suction::new();
    let urdf = robot.urdf();
    let tool = ToolGeometry::default();
    let (finger_r, _) = cylinder(urdf, "suc_finger_link");
    let (tip_r, tip_len) = cylinder(urdf, "suc_fingertip_link");
    assert_eq!(tool.finger_radius_m, finger_r);
    assert_eq!(tool.sweep_radius_m, tip_r);
    assert_eq!(tool.cup_length_m, tip_len);
    assert_eq!(tool.cup_length_m, CUP_M);
    let bend = urdf.joints.iter().find(|j| j.name == "suc_fingertip_joint").expect("rotary fingertip joint");
    assert_eq!((bend.limit.lower, bend.limit.upper), (0.0, tool.max_bend_rad));
    // The cup (3 cm) fits inside the fingertip link's sweep.
    assert!(tool.cup_radius_m <= tool.sweep_radius_m);
}
