//! The fast default with the real EfficientNet-Lite0 weights on the shared
//! real APC 2016 bin: trained on three frames, it must segment a fourth.
//!
//! Needs `scripts/fetch-weights.sh` and `../shared/data` (or
//! `$CLUTTER_SHARED_DATA`); says SKIPPED without them (and fails under CI,
//! where both must be present).

use std::path::PathBuf;

use burn::tensor::Device;
use seg_net::data::load_toolbox_frames;
use seg_net::metrics::PixelEvaluator;
use seg_net::train::train;
use seg_net::{FeatureCache, FrozenFront, SegNet, SegNetConfig, Segmenter, TrainConfig, encode_depth};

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

#[test]
fn three_real_frames_teach_the_fourth() {
    let Some((weights, data)) = inputs() else { return };
    // The labels index the full APC 2016 object list (first column of the table).
    let table = std::fs::read_to_string(data.join("apc2016-objects.tsv")).unwrap();
    let classes: Vec<String> = table
        .lines()
        .skip(1)
        .filter_map(|l| l.split('\t').next())
        .filter(|s| !s.is_empty())
        .map(String::from)
        .collect();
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
    // Three frames teach little about a fourth view: 0.76 mean with the
    // seeded initialisation; 0.60–0.69 (weakest object 0.30–0.63) with other
    // initialisations. Untrained, the net labels nothing right.
    assert!(m.mean_f1 > 0.45, "{m:?}");
    assert!(m.per_class.values().all(|c| c.f1 > 0.2), "{m:?}");
    assert!(report.epoch_loss[9] < report.epoch_loss[0] * 0.25, "{:?}", report.epoch_loss);
}
