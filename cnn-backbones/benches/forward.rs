//! Criterion benchmarks of the CNN forward passes at the detector's input
//! size (720 × 405, features to stride 16) and EfficientNet-Lite0's ImageNet
//! size (224 × 224 logits), on burn's `flex` CPU backend.
//!
//! `cargo bench -p cnn-backbones` (EfficientNet needs
//! `scripts/fetch-weights.sh` first; without the weights only VGG-16, with
//! random weights, is measured).

use std::hint::black_box;

use burn::tensor::{Device, Tensor};
use cnn_backbones::{Backbone, EfficientNetConfig, EfficientNetLite0, Vgg16, default_weights_path};
use criterion::{Criterion, criterion_group, criterion_main};

fn benches(c: &mut Criterion) {
    let device = Device::default();
    let x224 = Tensor::<4>::zeros([1, 3, 224, 224], &device);
    let x720 = Tensor::<4>::zeros([1, 3, 405, 720], &device);
    let mut g = c.benchmark_group("cnn_forward");
    g.sample_size(10);
    let weights = default_weights_path(cnn_backbones::EFFICIENTNET_LITE0_FILE);
    match EfficientNetLite0::load(&weights, EfficientNetConfig::default(), &device) {
        Ok(net) => {
            g.bench_function("effnet_lite0_logits_224", |b| {
                b.iter(|| black_box(net.logits(x224.clone()).expect("3-channel input").into_data()))
            });
            g.bench_function("effnet_lite0_features_720x405_s16", |b| {
                b.iter(|| {
                    let f = net.forward_features(x720.clone(), 16).expect("3-channel input");
                    black_box(f.last().map(|f| f.tensor.to_data()))
                })
            });
        }
        Err(e) => eprintln!("EfficientNet-Lite0 skipped: {e} (run scripts/fetch-weights.sh)"),
    }
    let vgg = Vgg16::random([64, 128, 256, 512, 512], 1, &device);
    g.bench_function("vgg16_conv_720x405_s16", |b| {
        b.iter(|| {
            let f = vgg.forward_features(x720.clone(), 16).expect("3-channel input");
            black_box(f.last().map(|f| f.tensor.to_data()))
        })
    });
    g.finish();
}

criterion_group!(forward, benches);
criterion_main!(forward);
