#![no_main]
//! URDF chains: an error or a chain whose forward kinematics at zero is finite.
use libfuzzer_sys::fuzz_target;
use ur10_kinematics::chain::SerialChain;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(chain) = SerialChain::from_urdf_str(text, "base_link", "tool0") {
        let q = vec![0.0; chain.dof()];
        if let Ok(pose) = chain.fk(&q) {
            clutter_fuzz::assert_finite("pose", pose.to_homogeneous().iter().copied());
        }
    }
});
