#![no_main]
//! COCO ground truth and results files: an error or finite boxes.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let gt = clutter_fuzz::scratch_file("annotations.json", data);
    if let Ok((boxes, names)) = densecap_net::coco::read_ground_truth(&gt) {
        for b in &boxes {
            assert!(b.class < names.len());
            clutter_fuzz::assert_finite("box", [b.bbox.x0, b.bbox.y0, b.bbox.x1, b.bbox.y1].map(f64::from));
        }
        let _ = densecap_net::coco::read_detections(&gt, &gt);
    }
});
