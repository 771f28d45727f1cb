#![no_main]
//! 16-bit depth PNGs in every encoding: an error or finite, non-negative depth.
use libfuzzer_sys::fuzz_target;
use rgbd_fusion::io::{DepthEncoding, decode_depth_png};

fuzz_target!(|data: &[u8]| {
    for enc in [DepthEncoding::MILLIMETRES, DepthEncoding::Apc2016BitRotated] {
        if let Ok(d) = decode_depth_png(data, enc, "fuzz") {
            assert_eq!(d.as_slice().len(), d.width() as usize * d.height() as usize);
            assert!(d.as_slice().iter().all(|z| z.is_finite() && *z >= 0.0));
        }
    }
});
