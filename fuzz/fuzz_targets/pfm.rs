#![no_main]
//! PFM float maps: an error or a map of the size it declares.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(img) = rgbd_fusion::io::decode_pfm(data, "fuzz") {
        assert_eq!(img.data.len(), img.width as usize * img.height as usize);
    }
});
