#![no_main]
//! Keyframe motion YAML: an error or a motion.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let _ = ur10_kinematics::motion::Motion::from_yaml(text);
});
