#![no_main]
//! ROS CameraInfo YAML and Open3D intrinsic JSON: an error or finite
//! intrinsics.
use libfuzzer_sys::fuzz_target;
use rgbd_fusion::io::{parse_open3d_intrinsic, parse_ros_camera_info};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let check = |k: &rgbd_fusion::CameraIntrinsics| {
        clutter_fuzz::assert_finite("intrinsics", [k.fx(), k.fy(), k.cx(), k.cy()]);
        assert!(k.fx() > 0.0 && k.fy() > 0.0 && k.width() > 0 && k.height() > 0);
    };
    if let Ok((k, _)) = parse_ros_camera_info(text, "fuzz") {
        check(&k);
    }
    if let Ok(k) = parse_open3d_intrinsic(text, "fuzz") {
        check(&k);
    }
});
