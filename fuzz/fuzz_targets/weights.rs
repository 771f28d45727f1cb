#![no_main]
//! Weight files (legacy and zip `.pth`, safetensors) through the loader:
//! an error or finite tensors whose shapes match their data.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = clutter_fuzz::scratch_file("weights.bin", data);
    if let Ok(dict) = cnn_backbones::load_state_dict(&path) {
        for name in dict.keys() {
            let t = dict.get(name).expect("listed key");
            assert_eq!(t.shape.iter().product::<usize>(), t.data.len(), "{name}");
            assert!(t.data.iter().all(|v| v.is_finite()), "{name}");
        }
    }
    // The in-memory readers directly, too.
    let _ = cnn_backbones::weights::legacy::read_legacy(data);
    let _ = cnn_backbones::weights::read_safetensors(data);
});
