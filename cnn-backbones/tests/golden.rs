//! The pretrained EfficientNet-Lite0 against the golden logits of
//! `../shared/data/effnet-lite0-golden` (an independent float32 reference).
//! Needs the weights (`scripts/fetch-weights.sh`); SKIPPED without them
//! except under CI.

use std::path::PathBuf;

use burn::tensor::Device;
use cnn_backbones::weights::legacy;
use cnn_backbones::{Backbone, BatchNormMode, EfficientNetConfig, EfficientNetLite0, default_weights_path};

fn require(path: PathBuf, what: &str) -> Option<PathBuf> {
    if path.exists() {
        return Some(path);
    }
    assert!(std::env::var_os("CI").is_none(), "{what} missing at {} under CI", path.display());
    eprintln!("SKIPPED: {what} not found at {}", path.display());
    None
}

fn golden_dir() -> Option<PathBuf> {
    let base = std::env::var_os("CLUTTER_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"));
    require(base.join("effnet-lite0-golden"), "shared data effnet-lite0-golden (set CLUTTER_SHARED_DATA)")
}

fn weights() -> Option<PathBuf> {
    require(
        default_weights_path(cnn_backbones::EFFICIENTNET_LITE0_FILE),
        "EfficientNet-Lite0 weights (run scripts/fetch-weights.sh)",
    )
}

fn read_rgb(path: &std::path::Path) -> (Vec<u8>, usize, usize) {
    let image = image::open(path).unwrap();
    assert_eq!(image.color(), image::ColorType::Rgb8, "{}", path.display());
    let rgb = image.into_rgb8();
    assert_eq!(rgb.dimensions(), (224, 224), "{}", path.display());
    (rgb.into_raw(), 224, 224)
}

fn top5(v: &[f32]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[b].total_cmp(&v[a]));
    idx.truncate(5);
    idx
}

#[test]
fn golden_logits_and_top5_match_the_reference() {
    let (Some(dir), Some(w)) = (golden_dir(), weights()) else { return };
    let device = Device::default();
    let net = EfficientNetLite0::load(&w, EfficientNetConfig::default(), &device).unwrap();
    let reference: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("logits.json")).unwrap()).unwrap();
    let names = ["astronaut", "cat", "chelsea", "coffee", "rocket"];
    let mut max_err = 0f32;
    for name in names {
        let (rgb, width, height) = read_rgb(&dir.join(format!("{name}_224.png")));
        let x = net.normalization().image_to_tensor(&rgb, width, height, &device).unwrap();
        let got: Vec<f32> = net.logits(x).unwrap().into_data().try_to_vec().unwrap();
        let want: Vec<f32> =
            reference[name]["logits"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap() as f32).collect();
        assert_eq!(got.len(), 1000);
        assert_eq!(top5(&got), top5(&want), "{name}: top-5 classes differ");
        let want_top: Vec<usize> =
            reference[name]["top5"].as_array().unwrap().iter().map(|t| t["index"].as_u64().unwrap() as usize).collect();
        assert_eq!(top5(&got), want_top, "{name}: top-5 differs from the listed classes");
        let err = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0f32, f32::max);
        max_err = max_err.max(err);
    }
    assert!(max_err < 1e-3, "max |Δlogit| {max_err}");
}

#[test]
fn frozen_batch_norm_equals_folded() {
    let (Some(dir), Some(w)) = (golden_dir(), weights()) else { return };
    let device = Device::default();
    let cfg = |batch_norm| EfficientNetConfig { batch_norm, classifier: false };
    let folded = EfficientNetLite0::load(&w, cfg(BatchNormMode::Fold), &device).unwrap();
    let frozen = EfficientNetLite0::load(&w, cfg(BatchNormMode::Frozen), &device).unwrap().freeze_stages(3);
    assert!(frozen.blocks[0].depthwise.bn.is_some() && folded.blocks[0].depthwise.bn.is_none());
    let (rgb, width, height) = read_rgb(&dir.join("coffee_224.png"));
    let x = folded.normalization().image_to_tensor(&rgb, width, height, &device).unwrap();
    let a = folded.forward_features(x.clone(), 16).unwrap();
    let b = frozen.forward_features(x, 16).unwrap();
    assert_eq!(a.len(), b.len());
    let last_a: Vec<f32> = a.last().unwrap().tensor.to_data().try_to_vec().unwrap();
    let last_b: Vec<f32> = b.last().unwrap().tensor.to_data().try_to_vec().unwrap();
    let scale = last_a.iter().fold(0f32, |m, v| m.max(v.abs()));
    let diff = last_a.iter().zip(&last_b).map(|(p, q)| (p - q).abs()).fold(0f32, f32::max);
    assert!(diff <= 1e-4 * scale.max(1.0), "fold vs frozen differ by {diff} (scale {scale})");
    // Stride-16 output of a 224 input is 14 × 14 × 112.
    assert_eq!(a.last().unwrap().tensor.dims(), [1, 112, 14, 14]);
    let levels = frozen.levels();
    assert!(levels[..4].iter().all(|l| l.frozen) && !levels[4].frozen, "{levels:?}");
}

#[test]
fn frozen_stages_get_no_gradient() {
    let Some(w) = weights() else { return };
    let device = Device::default().autodiff();
    let cfg = EfficientNetConfig { batch_norm: BatchNormMode::Frozen, classifier: false };
    let net = EfficientNetLite0::load(&w, cfg, &device).unwrap().freeze_stages(3);
    let x = burn::tensor::Tensor::<4>::ones([1, 3, 64, 64], &device);
    let feats = net.forward_features(x, 16).unwrap();
    let grads = feats.last().unwrap().tensor.clone().sum().backward();
    // Stem and stages 0–2 (blocks 0–4) frozen; stage 3 onwards trainable.
    assert!(net.stem.conv.weight.val().grad(&grads).is_none());
    assert!(net.blocks[4].project.conv.weight.val().grad(&grads).is_none());
    assert!(net.blocks[5].project.conv.weight.val().grad(&grads).is_some());
    assert!(net.blocks[10].depthwise.conv.weight.val().grad(&grads).is_some());
    // Frozen BatchNorm statistics never train.
    assert!(net.blocks[10].depthwise.bn.as_ref().unwrap().scale.val().grad(&grads).is_none());
}

#[test]
fn own_legacy_reader_equals_pytorch_reader_on_the_real_file() {
    let Some(w) = weights() else { return };
    let ours = legacy::read_legacy(&std::fs::read(&w).unwrap()).unwrap();
    let theirs = pytorch_reader::PytorchReader::new(&w).unwrap();
    assert_eq!(ours.len(), 296);
    assert_eq!(ours.len(), theirs.len());
    let mut compared = 0;
    for (name, t) in theirs.tensors() {
        let mine = ours.get(name).unwrap_or_else(|| panic!("{name} missing"));
        assert_eq!(mine.shape, t.shape(), "{name}");
        if t.dtype() == pytorch_reader::DType::F32 {
            let bytes = t.read().unwrap();
            let vals: Vec<f32> = bytes.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
            assert_eq!(mine.data, vals, "{name}");
            compared += 1;
        }
    }
    let counters = ours.keys().filter(|k| k.ends_with("num_batches_tracked")).count();
    assert_eq!(counters, 49);
    assert_eq!(compared, 296 - counters, "every float tensor compared");
    // The stem is stored [kh][kw][ci][co] (strides 1, 32, 288, 96): element
    // (o, i, y, x) is storage[o + 32·i + 288·y + 96·x], not the row-major slot.
    let stem = ours.get("_conv_stem.weight").unwrap();
    assert_eq!(stem.shape, vec![32, 3, 3, 3]);
}

#[test]
fn the_first_blocks_then_the_rest_equal_the_stride_16_features() {
    let Some(w) = weights() else { return };
    let device = Device::default();
    let net =
        EfficientNetLite0::load(&w, EfficientNetConfig { classifier: false, ..Default::default() }, &device).unwrap();
    let x = burn::tensor::Tensor::<4>::random([1, 3, 96, 128], burn::tensor::Distribution::Uniform(-1.0, 1.0), &device);
    let whole = net.forward_features(x.clone(), 16).unwrap().pop().unwrap().tensor;
    let below = net.forward_blocks(x, 8).unwrap(); // stride 16, 80 channels: stage 4's input
    assert_eq!(below.dims(), [1, 80, 6, 8]);
    let top = net.blocks[8..11].iter().fold(below, |y, b| b.forward(y));
    let (a, b): (Vec<f32>, Vec<f32>) = (whole.into_data().try_to_vec().unwrap(), top.into_data().try_to_vec().unwrap());
    assert_eq!(a.len(), 112 * 6 * 8);
    assert!(a.iter().zip(&b).all(|(p, q)| (p - q).abs() <= 1e-5 * p.abs().max(1.0)));
    assert!(net.forward_blocks(burn::tensor::Tensor::<4>::zeros([1, 3, 32, 32], &device), 17).is_err());
}
