//! Forward-pass timings (release): EfficientNet-Lite0 at 224 × 224
//! (classifier) and at 720 × 405 (features to stride 16), and the VGG-16
//! conv stack (to conv5_3) at 720 × 405.
//!
//! ```text
//! scripts/fetch-weights.sh   # EfficientNet weights; VGG-16 uses random weights (same cost)
//! RAYON_NUM_THREADS=2 cargo run --release -p cnn-backbones --example bench -- --runs 5 --json
//! ```

use std::time::Instant;

use burn::tensor::{Device, Tensor};
use cnn_backbones::{Backbone, EfficientNetConfig, EfficientNetLite0, Vgg16, default_weights_path};

fn median_ms(runs: usize, mut f: impl FnMut()) -> f64 {
    f(); // warm-up
    let mut t: Vec<f64> = (0..runs.max(1))
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let runs: usize = args
        .iter()
        .position(|a| a == "--runs")
        .and_then(|i| args.get(i + 1))
        .map(|r| r.parse())
        .transpose()?
        .unwrap_or(5);
    let json = args.iter().any(|a| a == "--json");
    let device = Device::default();
    let weights = default_weights_path(cnn_backbones::EFFICIENTNET_LITE0_FILE);
    let effnet = EfficientNetLite0::load(&weights, EfficientNetConfig::default(), &device)
        .map_err(|e| format!("{e} (run scripts/fetch-weights.sh)"))?;
    let x224 = Tensor::<4>::zeros([1, 3, 224, 224], &device);
    let x720 = Tensor::<4>::zeros([1, 3, 405, 720], &device);
    let eff_224 = median_ms(runs, || {
        let _ = effnet.logits(x224.clone()).map(|l| l.into_data());
    });
    let eff_720 = median_ms(runs, || {
        let _ = effnet.forward_features(x720.clone(), 16).map(|f| f.last().map(|f| f.tensor.to_data()));
    });
    let vgg = Vgg16::random([64, 128, 256, 512, 512], 1, &device);
    let vgg_720 = median_ms(runs, || {
        let _ = vgg.forward_features(x720.clone(), 16).map(|f| f.last().map(|f| f.tensor.to_data()));
    });
    let threads = std::env::var("RAYON_NUM_THREADS").unwrap_or_else(|_| "default".into());
    if json {
        println!(
            "{{\"effnet_224_ms\": {eff_224:.1}, \"effnet_720x405_s16_ms\": {eff_720:.1}, \"vgg16_conv_720x405_ms\": {vgg_720:.1}, \"runs\": {runs}, \"threads\": \"{threads}\"}}"
        );
    } else {
        println!("EfficientNet-Lite0 224×224 logits:        {eff_224:.1} ms");
        println!("EfficientNet-Lite0 720×405 to stride 16: {eff_720:.1} ms");
        println!("VGG-16 conv stack 720×405 (conv5_3):     {vgg_720:.1} ms");
        println!("(median of {runs} runs, RAYON_NUM_THREADS={threads})");
    }
    Ok(())
}
