//! Loading a saved detector draws no random values: its layers stay lazy
//! until the saved record fills them (fast start-up), so the caller's random
//! stream is left as it was.
//!
//! Alone in its own test binary on purpose: the backend's random stream is
//! one per process, and any test running beside this one in the same binary
//! (each net's construction seeds and draws from it) would move it.

use burn::tensor::{Device, Distribution, Tensor};
use densecap_net::{DenseCap, DenseCapConfig};

#[test]
fn loading_a_detector_leaves_the_random_stream_alone() {
    let device = Device::default();
    let config = DenseCapConfig::fast(vec!["a".into(), "b".into()]);
    let saved = DenseCap::new_seeded(config.clone(), 5, &device).unwrap();
    let dir = std::env::temp_dir().join(format!("densecap-lazy-load-{}", std::process::id()));
    saved.save(&dir).unwrap();
    let draw =
        || Tensor::<1>::random([16], Distribution::Default, &device).into_data().iter::<f32>().collect::<Vec<_>>();
    device.seed(11);
    let untouched = draw();
    device.seed(11);
    let _loaded = DenseCap::load(&dir, Some(&config), &device).unwrap();
    assert_eq!(draw(), untouched, "loading drew random values");
    std::fs::remove_dir_all(&dir).ok();
}
