#![no_main]
//! 8-bit label and 16-bit id PNGs, with and without an expected size.
use libfuzzer_sys::fuzz_target;
use rgbd_fusion::io::{decode_gray8_png, decode_gray16_png};

fuzz_target!(|data: &[u8]| {
    if let Ok(g) = decode_gray8_png(data, "fuzz", None) {
        assert_eq!(g.data.len(), g.width as usize * g.height as usize);
    }
    if let Ok(g) = decode_gray8_png(data, "fuzz", Some((64, 48))) {
        assert_eq!((g.width, g.height), (64, 48));
    }
    if let Ok((w, h, v)) = decode_gray16_png(data, "fuzz") {
        assert_eq!(v.len(), w as usize * h as usize);
    }
});
