//! Loading a saved segmenter draws no random values: its layers stay lazy
//! until the saved record fills them (fast start-up), so the caller's random
//! stream is left as it was.
//!
//! Alone in its own test binary on purpose: the backend's random stream is
//! one per process, and any test running beside this one in the same binary
//! (each net's construction seeds and draws from it) would move it.

use burn::tensor::{Device, Distribution, Tensor};
use seg_net::{SegNet, SegNetConfig};

#[test]
fn loading_a_segmenter_leaves_the_random_stream_alone() {
    let device = Device::default();
    let config = SegNetConfig::faithful(vec!["square".into(), "disc".into()]);
    let net = SegNet::new(config.clone(), &device).unwrap();
    let dir = std::env::temp_dir().join(format!("seg-net-lazy-load-{}", std::process::id()));
    net.save(&dir).unwrap();
    let draw =
        || Tensor::<1>::random([16], Distribution::Default, &device).into_data().iter::<f32>().collect::<Vec<_>>();
    device.seed(11);
    let untouched = draw();
    device.seed(11);
    let _loaded = SegNet::load(&dir, Some(&config), &device).unwrap();
    assert_eq!(draw(), untouched, "loading drew random values");
    std::fs::remove_dir_all(&dir).ok();
}
