#![no_main]
//! A scene-sim data set root's dataset.json: an error, never a panic.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = clutter_fuzz::scratch_file("dataset.json", data);
    let _ = clutter_pipeline::dataset::DataSet::open(path.parent().expect("scratch folder"));
});
