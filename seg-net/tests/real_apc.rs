//! The fast default with the real EfficientNet-Lite0 weights on the shared
//! real APC 2016 bin: trained on three frames, it must segment a fourth.
//!
//! Needs `scripts/fetch-weights.sh` and `../shared/data` (or
//! `$CLUTTER_SHARED_DATA`); says SKIPPED without them (and fails under CI,
//! where both must be present).

use std::path::PathBuf;

use burn::tensor::{Device, Tensor};
use seg_net::data::load_toolbox_frames;
use seg_net::metrics::PixelEvaluator;
use seg_net::train::train;
use seg_net::{FeatureCache, FrozenFront, SegError, SegNet, SegNetConfig, Segmenter, TrainConfig, encode_depth};

fn inputs() -> Option<(PathBuf, PathBuf)> {
    let weights = cnn_backbones::default_weights_path(cnn_backbones::EFFICIENTNET_LITE0_FILE);
    let data = std::env::var_os("CLUTTER_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/data")));
    if weights.is_file() && data.join("apc2016-shelf-bin-b").is_dir() {
        return Some((weights, data));
    }
    let missing = format!("{} or {}", weights.display(), data.display());
    assert!(std::env::var_os("CI").is_none(), "missing under CI: {missing}");
    eprintln!("SKIPPED: {missing} missing (run scripts/fetch-weights.sh; put the shared data beside the checkout)");
    None
}

/// The full APC 2016 object list (first column of the shared table), which the labels index.
fn apc_classes(data: &std::path::Path) -> Vec<String> {
    let table = std::fs::read_to_string(data.join("apc2016-objects.tsv")).unwrap();
    table.lines().skip(1).filter_map(|l| l.split('\t').next()).filter(|s| !s.is_empty()).map(String::from).collect()
}

/// Every value of `t`.
fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().iter::<f32>().collect()
}

fn close(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-4 * x.abs().max(1.0))
}

/// Trains `net` for 3 epochs on `cache` (the loss must fall), saves it,
/// reloads it as `cfg` and checks the reloaded net has the trained values
/// of `probe` and segments `f` as the trained one: the reloaded net and
/// its directory (`name` in the temporary folder).
fn train_save_reload(
    mut net: SegNet,
    cache: &FeatureCache,
    cfg: &SegNetConfig,
    f: &seg_net::FrontFeatures,
    probe: impl Fn(&SegNet) -> Vec<f32>,
    name: &str,
) -> (SegNet, PathBuf) {
    let report = train(&mut net, cache, &TrainConfig::paper(3), None, |_| {}).unwrap();
    assert!(report.epoch_loss[2] < report.epoch_loss[0], "{:?}", report.epoch_loss);
    let net = net.valid();
    let dir = std::env::temp_dir().join(format!("seg-net-{name}-{}", std::process::id()));
    net.save(&dir).unwrap();
    let loaded = SegNet::load(&dir, Some(cfg), &Device::default()).unwrap();
    assert_eq!(probe(&loaded), probe(&net));
    assert_eq!(net.segment(f).unwrap(), loaded.segment(f).unwrap());
    (loaded, dir)
}

#[test]
fn three_real_frames_teach_the_fourth() {
    let Some((weights, data)) = inputs() else { return };
    let classes = apc_classes(&data);
    let bin = data.join("apc2016-shelf-bin-b");
    let config = SegNetConfig::fast(classes.clone());
    let device = Device::default();
    let front = FrozenFront::load(&config, &weights, &device).unwrap();
    let frames = load_toolbox_frames(&bin, &classes, Some(0..4)).unwrap();
    assert_eq!(frames.len(), 4);
    let mut cache = FeatureCache::new(config.planes(), 2);
    for f in &frames[..3] {
        let d = encode_depth(config.depth, &f.depth, &f.cam).unwrap();
        cache.add(&front, &f.rgb, d.as_ref(), &f.labels, true).unwrap();
    }
    let mut net = SegNet::new(config.clone(), &device.clone().autodiff()).unwrap();
    let report = train(&mut net, &cache, &TrainConfig::paper(10), None, |_| {}).unwrap();
    let seg = Segmenter::new(front, &net).unwrap();
    let test = &frames[3];
    let d = encode_depth(config.depth, &test.depth, &test.cam).unwrap();
    let labels = seg.segment(&test.rgb, d.as_ref()).unwrap().labels(Some(&test.known)).unwrap();
    let mut eval = PixelEvaluator::default();
    eval.add(&labels, &test.labels).unwrap();
    let m = eval.finish();
    eprintln!("losses {:?}, pixel F1 {:.3}, per class {:?}", report.epoch_loss, m.mean_f1, m.per_class);
    assert_eq!(m.per_class.len(), 4);
    // Three frames teach little about a fourth view: 0.726 mean with the
    // seeded initialisation (the same every run, the other tests of this
    // binary training beside it); 0.60–0.69 (weakest object 0.30–0.63) with
    // other initialisations. Untrained, the net labels nothing right.
    assert!(m.mean_f1 > 0.45, "{m:?}");
    assert!(m.per_class.values().all(|c| c.f1 > 0.2), "{m:?}");
    assert!(report.epoch_loss[9] < report.epoch_loss[0] * 0.25, "{:?}", report.epoch_loss);
}

#[test]
fn fine_tuned_blocks_start_pretrained_train_and_round_trip() {
    let Some((weights, data)) = inputs() else { return };
    let device = Device::default();
    // Half size keeps the backward pass through the blocks cheap.
    let frozen_cfg = SegNetConfig { max_side_px: 320, ..SegNetConfig::fast(apc_classes(&data)) };
    let cfg = SegNetConfig { tuned_blocks: 3, ..frozen_cfg.clone() };
    // A tuned net must start from the pretrained blocks.
    assert!(matches!(SegNet::new(cfg.clone(), &device), Err(SegError::InvalidConfig { field: "tuned_blocks", .. })));
    let frozen = FrozenFront::load(&frozen_cfg, &weights, &device).unwrap();
    let front = FrozenFront::load(&cfg, &weights, &device).unwrap();
    let frames = load_toolbox_frames(data.join("apc2016-shelf-bin-b"), &frozen_cfg.classes, Some(0..2)).unwrap();
    let hha = |i: usize| encode_depth(cfg.depth, &frames[i].depth, &frames[i].cam).unwrap();
    let whole = frozen.extract(&frames[0].rgb, hha(0).as_ref(), false).unwrap();
    let below = front.extract(&frames[0].rgb, hha(0).as_ref(), false).unwrap();
    // Stride 8 of both branches, and the two branches entering stage 4 (80 channels at stride 16).
    let [_, _, h8, w8] = whole.tensor.dims();
    assert_eq!(below.tensor.dims(), [1, 80, h8, w8]);
    assert_eq!(below.tuned_input.as_ref().unwrap().dims(), [2, 80, h8.div_ceil(2), w8.div_ceil(2)]);
    // Before training, the trunk is the frozen front's output.
    let net = SegNet::from_pretrained(&front, 1, &device.clone().autodiff()).unwrap();
    let trunk = |n: &SegNet, f: &seg_net::FrontFeatures| {
        values(n.head.trunk(f.tensor.clone(), f.tuned_input.clone(), f.context.clone()))
    };
    let whole_v = values(whole.tensor.clone());
    assert!(close(&whole_v, &trunk(&net.valid(), &below)));
    // Two blocks (part of stage 4) start at 112 channels; the trunk still equals the front.
    let two = SegNetConfig { tuned_blocks: 2, ..cfg.clone() };
    let front2 = FrozenFront::load(&two, &weights, &device).unwrap();
    let below2 = front2.extract(&frames[0].rgb, hha(0).as_ref(), false).unwrap();
    assert_eq!(below2.tuned_input.as_ref().unwrap().dims()[1], 112);
    assert!(close(&whole_v, &trunk(&SegNet::from_pretrained(&front2, 1, &device).unwrap(), &below2)));
    // Features of the frozen front do not fit a tuned net, nor the other way round.
    let frozen_net = SegNet::new(frozen_cfg.clone(), &device).unwrap();
    assert!(matches!(net.valid().segment(&whole), Err(SegError::ModelMismatch { .. })));
    assert!(matches!(frozen_net.segment(&below), Err(SegError::ModelMismatch { .. })));
    assert!(matches!(
        SegNet::from_pretrained(&front2, 1, &device).unwrap().segment(&below),
        Err(SegError::ModelMismatch { .. })
    ));

    let depthwise = |n: &SegNet| values(n.head.tuned[2].depthwise.conv.weight.val());
    let before = depthwise(&net);
    let mut cache = FeatureCache::new(cfg.planes(), 2);
    for (i, f) in frames.iter().enumerate() {
        cache.add(&front, &f.rgb, hha(i).as_ref(), &f.labels, true).unwrap();
    }
    let (loaded, dir) = train_save_reload(net, &cache, &cfg, &below, depthwise, "tuned");
    assert!(before.iter().zip(&depthwise(&loaded)).any(|(a, b)| a != b), "the tuned blocks did not train");
    // The whole segmenter runs from images.
    let seg = Segmenter::new(front, &loaded).unwrap();
    let scores = seg.segment(&frames[1].rgb, hha(1).as_ref()).unwrap();
    assert_eq!((scores.width(), scores.height()), (frames[1].rgb.width(), frames[1].rgb.height()));
    // A fine-tuned model is not the frozen one asked for.
    let e = SegNet::load(&dir, Some(&frozen_cfg), &device).unwrap_err();
    assert!(matches!(&e, SegError::ModelMismatch { message, .. } if message.contains("tuned blocks")), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn stride32_context_is_the_last_block_trains_and_round_trips() {
    let Some((weights, data)) = inputs() else { return };
    let device = Device::default();
    let plain_cfg = SegNetConfig { max_side_px: 320, ..SegNetConfig::fast(apc_classes(&data)) };
    let cfg = SegNetConfig { context: 16, ..plain_cfg.clone() };
    let plain = FrozenFront::load(&plain_cfg, &weights, &device).unwrap();
    let front = FrozenFront::load(&cfg, &weights, &device).unwrap();
    let frames = load_toolbox_frames(data.join("apc2016-shelf-bin-b"), &cfg.classes, Some(0..2)).unwrap();
    let hha = |i: usize| encode_depth(cfg.depth, &frames[i].depth, &frames[i].cam).unwrap();
    let without = plain.extract(&frames[0].rgb, hha(0).as_ref(), false).unwrap();
    let with = front.extract(&frames[0].rgb, hha(0).as_ref(), false).unwrap();
    // The stride-8 features are the plain front's; the context is both
    // branches' last block (320 channels each) at stride 32.
    assert!(without.context.is_none());
    assert_eq!(values(with.tensor.clone()), values(without.tensor.clone()));
    let [_, _, h8, w8] = with.tensor.dims();
    assert_eq!(with.context.as_ref().unwrap().dims(), [1, 640, h8.div_ceil(4), w8.div_ceil(4)]);
    // The trunk puts the projection behind the front's 304 channels, at stride 8.
    let net = SegNet::new(cfg.clone(), &device.clone().autodiff()).unwrap();
    let trunk = net.valid().head.trunk(with.tensor.clone(), None, with.context.clone());
    assert_eq!(trunk.dims(), [1, 304 + 16, h8, w8]);
    let head_part = values(trunk.narrow(1, 0, 304));
    assert!(close(&head_part, &values(with.tensor.clone())));
    // Features without context do not fit a context net, nor the other way round.
    let plain_net = SegNet::new(plain_cfg.clone(), &device).unwrap();
    assert!(matches!(net.valid().segment(&without), Err(SegError::ModelMismatch { .. })));
    assert!(matches!(plain_net.segment(&with), Err(SegError::ModelMismatch { .. })));

    let projection = |n: &SegNet| values(n.head.context.as_ref().unwrap().conv.weight.val());
    let before = projection(&net);
    let mut cache = FeatureCache::new(cfg.planes(), 2);
    let plain_bytes = {
        let mut c = FeatureCache::new(cfg.planes(), 2);
        c.add(&plain, &frames[0].rgb, hha(0).as_ref(), &frames[0].labels, false).unwrap();
        c.bytes()
    };
    for (i, f) in frames.iter().enumerate() {
        cache.add(&front, &f.rgb, hha(i).as_ref(), &f.labels, true).unwrap();
    }
    // Each view holds the context on top of the plain features: 640 channels at 1/16 of the pixels.
    let context_floats = 640 * h8.div_ceil(4) * w8.div_ceil(4);
    assert_eq!(cache.bytes(), 4 * (plain_bytes + 4 * context_floats));
    let (loaded, dir) = train_save_reload(net, &cache, &cfg, &with, projection, "context");
    assert!(before.iter().zip(&projection(&loaded)).any(|(a, b)| a != b), "the context projection did not train");
    let e = SegNet::load(&dir, Some(&plain_cfg), &device).unwrap_err();
    assert!(matches!(&e, SegError::ModelMismatch { message, .. } if message.contains("context")), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
