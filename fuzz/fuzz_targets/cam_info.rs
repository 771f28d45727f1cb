#![no_main]
//! The APC 2016 toolbox's cam.info.txt: an error or finite calibration.
use libfuzzer_sys::fuzz_target;
use rgbd_fusion::io::ApcCamInfo;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(info) = ApcCamInfo::parse(text, "fuzz") {
        let mut values: Vec<f64> = info.color_k.iter().chain(info.depth_k.iter()).copied().collect();
        let poses = info.world_from_camera.iter().map(|(_, p)| p).chain(info.world_from_bin.iter());
        for p in std::iter::once(&info.color_from_depth).chain(poses) {
            values.extend(p.to_homogeneous().iter().copied());
        }
        clutter_fuzz::assert_finite("cam.info.txt", values);
    }
});
