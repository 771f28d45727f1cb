#![no_main]
//! Colour images (PNG, JPEG): an error or an image of the size it declares.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(rgb) = rgbd_fusion::io::decode_rgb(data, "fuzz") {
        assert_eq!(rgb.as_raw().len(), 3 * rgb.width() as usize * rgb.height() as usize);
    }
});
