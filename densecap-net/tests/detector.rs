//! The whole detector on synthetic frames with the real EfficientNet-Lite0
//! weights: a tiny overfit case, the model directory, checkpoints and bad input.
//!
//! Needs `scripts/fetch-weights.sh`; says SKIPPED without the weights (and
//! fails under CI, where they must be present).

use std::collections::BTreeSet;
use std::path::PathBuf;

use burn::tensor::Device;
use densecap_net::anchors::{scaled_anchors, scaled_anchors_with_small};
use densecap_net::data::LabelledFrame;
use densecap_net::eval::{Classifier, cache_frames, evaluate};
use densecap_net::train::{TrainConfig, train};
use densecap_net::{BoxXyxy, DenseCap, DenseCapConfig, DetectError, FeatureExtractor};
use rgbd_fusion::{CameraIntrinsics, DepthImage, RgbImage};

const SIDE: usize = 320;

fn weights() -> Option<PathBuf> {
    let p = cnn_backbones::default_weights_path(cnn_backbones::EFFICIENTNET_LITE0_FILE);
    if p.is_file() {
        return Some(p);
    }
    assert!(std::env::var_os("CI").is_none(), "EfficientNet weights missing under CI: {}", p.display());
    eprintln!("SKIPPED: {} missing (run scripts/fetch-weights.sh)", p.display());
    None
}

/// Three classes of flat-coloured boxes on a textured grey background.
fn frame(id: u64, objects: &[(usize, [u32; 4])]) -> LabelledFrame {
    const COLOURS: [[u8; 3]; 3] = [[220, 40, 40], [40, 200, 60], [50, 70, 230]];
    let (w, h) = (320u32, 240u32);
    let mut rgb = RgbImage::new_black(w, h);
    for y in 0..h {
        for x in 0..w {
            let v = 110 + ((x * 7 + y * 13 + id as u32 * 5) % 23) as u8;
            rgb.put_pixel(x, y, [v, v, v]);
        }
    }
    for &(c, [x0, y0, x1, y1]) in objects {
        for y in y0..=y1 {
            for x in x0..=x1 {
                rgb.put_pixel(x, y, COLOURS[c]);
            }
        }
    }
    LabelledFrame {
        image_id: id,
        name: format!("frame-{id:06}"),
        rgb,
        depth: DepthImage::zeros(w, h),
        cam: CameraIntrinsics::new(300.0, 300.0, 159.5, 119.5, w, h).unwrap(),
        hha: None,
        objects: objects.iter().map(|&(c, b)| (c, BoxXyxy::from_pixel_range(b[0], b[1], b[2], b[3]))).collect(),
        known: objects.iter().map(|o| o.0).collect(),
        difficult: Default::default(),
    }
}

fn frames() -> Vec<LabelledFrame> {
    vec![
        frame(0, &[(0, [30, 40, 99, 109]), (1, [150, 120, 279, 179])]),
        frame(1, &[(2, [200, 20, 249, 139]), (0, [40, 140, 109, 209])]),
        frame(2, &[(1, [20, 20, 149, 79]), (2, [230, 90, 279, 209]), (0, [120, 140, 189, 209])]),
        frame(3, &[(2, [60, 60, 109, 179]), (1, [160, 30, 289, 89])]),
    ]
}

fn config() -> DenseCapConfig {
    let mut c = DenseCapConfig::fast(vec!["red".into(), "green".into(), "blue".into()]);
    c.longest_side_px = SIDE;
    c.anchors = scaled_anchors(SIDE);
    c.inference.proposals = 100;
    c
}

#[test]
fn overfits_a_few_frames_and_round_trips_the_model() {
    let Some(w) = weights() else { return };
    let device = Device::default();
    let cfg = config();
    let extractor = FeatureExtractor::load(&cfg, &w, &device).unwrap();
    let frames = frames();
    let cache = cache_frames(&extractor, &frames, true, |_, _| {}).unwrap();
    let mut model = DenseCap::new(cfg.clone(), &device.clone().autodiff()).unwrap();
    let mut tc = TrainConfig::short(25);
    tc.lr.base = 2e-4;
    let report = train(&mut model, &cache, &tc, None, |_| {}).unwrap();
    assert_eq!(report.epochs_run, 25);
    assert!(report.epoch_loss[24] < 0.5 * report.epoch_loss[0], "loss did not fall: {:?}", report.epoch_loss);
    let model = model.valid();
    let r = evaluate(&extractor, &model, &frames, Classifier::Softmax, |_| Ok(vec![])).unwrap();
    assert!(r.uninformed_map > 0.95, "overfit mAP {} (informed {})", r.uninformed_map, r.informed_map);
    assert!(r.f1 > 0.8, "overfit F1 {}", r.f1);
    // The boxes the head saw cover every object (in image pixels, as the ground truth).
    let [recall_50, recall_70] = r.proposal_recall.unwrap();
    assert_eq!(recall_50, 1.0, "proposal recall {:?}", r.proposal_recall);
    assert!(recall_70 <= recall_50 && recall_70 > 0.5, "proposal recall {:?}", r.proposal_recall);

    // The model directory round trip gives the same detections.
    let dir = std::env::temp_dir().join(format!("densecap-test-{}", std::process::id()));
    model.save(&dir).unwrap();
    let loaded = DenseCap::load(&dir, Some(&cfg), &device).unwrap();
    let feats = extractor.extract(&frames[0].rgb, None, false).unwrap();
    let a = model.detect(&feats, &[], None, 0).unwrap();
    let b = loaded.detect(&feats, &[], None, 0).unwrap();
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.class, y.class);
        assert!((x.score - y.score).abs() < 1e-5 && (x.bbox.x0 - y.bbox.x0).abs() < 1e-3);
    }
    // Another class list or another input size: a typed mismatch.
    let mut other = cfg.clone();
    other.classes.push("yellow".into());
    assert!(matches!(DenseCap::load(&dir, Some(&other), &device), Err(DetectError::ModelMismatch { .. })));
    let mut other = cfg.clone();
    other.longest_side_px = 720;
    assert!(matches!(DenseCap::load(&dir, Some(&other), &device), Err(DetectError::ModelMismatch { .. })));
    // Weights of another architecture under this config: a typed mismatch too.
    let mut cfg_json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("config.json")).unwrap()).unwrap();
    cfg_json["classes"] = serde_json::json!(["a", "b"]);
    std::fs::write(dir.join("config.json"), cfg_json.to_string()).unwrap();
    assert!(matches!(DenseCap::load(&dir, None, &device), Err(DetectError::ModelMismatch { .. })));
    std::fs::remove_dir_all(&dir).ok();

    // Informed: only known classes are reported.
    let known: BTreeSet<usize> = [1].into_iter().collect();
    let inf = model.detect(&feats, &[], Some(&known), 0).unwrap();
    assert!(!inf.is_empty() && inf.iter().all(|d| d.class == 1));

    // Test-time flip: the image and its mirror, merged, still find everything.
    let mut flip = model.valid();
    flip.set_inference(densecap_net::InferenceParams { flip_test: true, ..flip.config.inference }).unwrap();
    let r = evaluate(&extractor, &flip, &frames, Classifier::Softmax, |_| Ok(vec![])).unwrap();
    assert!(r.uninformed_map > 0.95 && r.f1 > 0.8, "flip-test mAP {} F1 {}", r.uninformed_map, r.f1);
    // The mirrored image's two views are nearly the image's two views swapped
    // (not exactly: the backbone pads its stride-2 convolutions on the right
    // and bottom), so its detections are the image's, mirrored, within 2 px.
    let rgb = &frames[0].rgb;
    let mirror = rgb.flipped_x();
    let detect = |img: &RgbImage| {
        let views = extractor.extract_views(img, None, true).unwrap();
        assert_eq!(views.iter().map(|v| v.flipped).collect::<Vec<_>>(), [false, true]);
        flip.detect_views(&views, &[], None, 0).unwrap().into_iter().filter(|d| d.score > 0.1).collect::<Vec<_>>()
    };
    let (plain, mirrored) = (detect(rgb), detect(&mirror));
    // One detection per object: the views' twins merged, none left at the mirrored place.
    let objects = frames[0].objects.len();
    assert!(plain.len() == objects && mirrored.len() == objects, "{plain:?} / {mirrored:?}");
    let w = rgb.width() as f32 - 1.0;
    for d in &plain {
        let want = [w - d.bbox.x1, d.bbox.y0, w - d.bbox.x0, d.bbox.y1];
        let twin = mirrored
            .iter()
            .find(|m| m.class == d.class && m.bbox.to_array().iter().zip(want).all(|(a, b)| (a - b).abs() < 2.0));
        assert!(
            twin.is_some_and(|m| (m.score - d.score).abs() < 1e-3),
            "no mirrored twin of {d:?} (want {want:?}) in {mirrored:?}"
        );
    }
}

#[test]
fn checkpoints_resume() {
    let Some(w) = weights() else { return };
    let device = Device::default();
    let cfg = config();
    let extractor = FeatureExtractor::load(&cfg, &w, &device).unwrap();
    let cache = cache_frames(&extractor, &frames()[..1], false, |_, _| {}).unwrap();
    let dir = std::env::temp_dir().join(format!("densecap-ckpt-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let mut tc = TrainConfig::short(1);
    tc.flips = false;
    let mut model = DenseCap::new(cfg.clone(), &device.clone().autodiff()).unwrap();
    let first = train(&mut model, &cache, &tc, Some(&dir), |_| {}).unwrap();
    assert_eq!((first.first_epoch, first.epochs_run), (0, 1));
    tc.epochs = 2;
    let mut fresh = DenseCap::new(cfg.clone(), &device.clone().autodiff()).unwrap();
    let second = train(&mut fresh, &cache, &tc, Some(&dir), |_| {}).unwrap();
    assert_eq!((second.first_epoch, second.epochs_run), (1, 1));
    // Other options than the checkpoint's: refused, not silently mixed.
    tc.seed = 99;
    let mut again = DenseCap::new(cfg, &device.autodiff()).unwrap();
    assert!(matches!(train(&mut again, &cache, &tc, Some(&dir), |_| {}), Err(DetectError::ModelMismatch { .. })));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_input_is_a_typed_error() {
    let Some(w) = weights() else { return };
    let device = Device::default();
    let mut cfg = config();
    let extractor = FeatureExtractor::load(&cfg, &w, &device).unwrap();
    // Empty image.
    assert!(matches!(extractor.extract(&RgbImage::new_black(0, 0), None, false), Err(DetectError::InvalidInput(_))));
    // Features of another extractor (HHA concat adds channels) do not fit.
    let feats = extractor.extract(&frames()[0].rgb, None, false).unwrap();
    cfg.depth.hha_concat = true;
    let model = DenseCap::new(cfg.clone(), &device).unwrap();
    assert!(matches!(model.detect(&feats, &[], None, 0), Err(DetectError::InvalidInput(_))));
    // An HHA detector without HHA, or with HHA of another size.
    let hha_extractor = FeatureExtractor::load(&cfg, &w, &device).unwrap();
    let rgb = &frames()[0].rgb;
    assert!(matches!(hha_extractor.extract(rgb, None, false), Err(DetectError::InvalidInput(_))));
    assert!(hha_extractor.extract(rgb, Some(&RgbImage::new_black(10, 10)), false).is_err());
    // HHA variants: the features grow by 3 (concat) and by a second backbone's 112 (HHA CNN).
    let hha = RgbImage::new_black(rgb.width(), rgb.height());
    assert_eq!(hha_extractor.extract(rgb, Some(&hha), false).unwrap().tensor.dims()[1], 112 + 3);
    let mut both = config();
    both.depth.hha_cnn = true;
    both.depth.hha_concat = true;
    let cnn = FeatureExtractor::load(&both, &w, &device).unwrap();
    let f = cnn.extract(rgb, Some(&hha), true).unwrap();
    assert_eq!(f.tensor.dims()[1], 2 * 112 + 3);
    assert!(DenseCap::new(both, &device).unwrap().detect(&f, &[], None, 0).is_ok());
    // Invalid configuration.
    let mut bad = config();
    bad.classes.clear();
    assert!(matches!(DenseCap::new(bad, &device), Err(DetectError::InvalidConfig { field: "classes", .. })));
    // Training without objects.
    let empty = densecap_net::FeatureCache::default();
    let mut m = DenseCap::new(config(), &device.autodiff()).unwrap();
    assert!(matches!(train(&mut m, &empty, &TrainConfig::short(1), None, |_| {}), Err(DetectError::NoTrainingData(_))));
    // Training options are checked before anything else.
    let no_head_samples = TrainConfig { head_samples: 0, ..TrainConfig::short(1) };
    assert!(matches!(
        train(&mut m, &empty, &no_head_samples, None, |_| {}),
        Err(DetectError::InvalidConfig { field: "head_samples", .. })
    ));
}

#[test]
fn distillation_moves_the_hha_features_towards_the_rgb_ones() {
    use cnn_backbones::{EfficientNetConfig, EfficientNetLite0};
    use densecap_net::distill::{DistillConfig, distill};
    let Some(w) = weights() else { return };
    let cfg = EfficientNetConfig { classifier: false, ..EfficientNetConfig::default() };
    let device = Device::default();
    let teacher = EfficientNetLite0::load(&w, cfg, &device).unwrap();
    let student = EfficientNetLite0::load(&w, cfg, &device.clone().autodiff()).unwrap();
    let fs = frames();
    // A stand-in "HHA": the colour image with its channels rotated.
    let hha: Vec<RgbImage> = fs
        .iter()
        .map(|f| {
            let mut h = f.rgb.clone();
            for p in h.as_raw_mut().chunks_exact_mut(3) {
                p.rotate_left(1);
            }
            h
        })
        .collect();
    let pairs: Vec<(&RgbImage, &RgbImage)> = fs.iter().map(|f| &f.rgb).zip(&hha).collect();
    let dc = DistillConfig { epochs: 4, lr: 1e-3, longest_side_px: 96, frozen_stages: 2, seed: 1 };
    let (_, rep) = distill(&teacher, student, &pairs, &dc, |_, _, _| {}).unwrap();
    assert!(rep.epoch_loss[3] < 0.7 * rep.epoch_loss[0], "{rep:?}");
    // A student on a plain device cannot learn: a typed error.
    let plain = EfficientNetLite0::load(&w, cfg, &device).unwrap();
    assert!(distill(&teacher, plain, &pairs, &dc, |_, _, _| {}).is_err());
}

#[test]
fn fine_tuned_blocks_start_pretrained_train_and_round_trip() {
    let Some(w) = weights() else { return };
    let device = Device::default();
    let frozen_cfg = config();
    let mut cfg = config();
    cfg.tuned_blocks = 3;
    // A tuned detector must start from the pretrained blocks.
    assert!(matches!(
        DenseCap::new(cfg.clone(), &device),
        Err(DetectError::InvalidConfig { field: "tuned_blocks", .. })
    ));
    let frozen = FeatureExtractor::load(&frozen_cfg, &w, &device).unwrap();
    let extractor = FeatureExtractor::load(&cfg, &w, &device).unwrap();
    let frames = frames();
    let below = extractor.extract(&frames[0].rgb, None, false).unwrap();
    assert_eq!(below.tensor.dims()[1], 80);
    // Before training the trunk is the frozen backbone's stride-16 output.
    let model = DenseCap::from_pretrained(&extractor, 1, &device.clone().autodiff()).unwrap();
    let whole: Vec<f32> = frozen.extract(&frames[0].rgb, None, false).unwrap().tensor.into_data().try_to_vec().unwrap();
    let trunk: Vec<f32> =
        model.valid().heads.trunk(below.tensor.clone(), None).unwrap().into_data().try_to_vec().unwrap();
    assert_eq!(whole.len(), trunk.len());
    assert!(whole.iter().zip(&trunk).all(|(a, b)| (a - b).abs() <= 1e-4 * a.abs().max(1.0)));
    // Inside stage 4 (two blocks tuned) the frozen part stops at 112 channels; the trunk still equals the backbone.
    let two = DenseCapConfig { tuned_blocks: 2, ..cfg.clone() };
    let ex2 = FeatureExtractor::load(&two, &w, &device).unwrap();
    let below2 = ex2.extract(&frames[0].rgb, None, false).unwrap();
    assert_eq!(below2.tensor.dims()[1], 112);
    let trunk2: Vec<f32> = DenseCap::from_pretrained(&ex2, 1, &device)
        .unwrap()
        .heads
        .trunk(below2.tensor.clone(), None)
        .unwrap()
        .into_data()
        .try_to_vec()
        .unwrap();
    assert!(whole.iter().zip(&trunk2).all(|(a, b)| (a - b).abs() <= 1e-4 * a.abs().max(1.0)));
    assert!(DenseCap::from_pretrained(&ex2, 1, &device).unwrap().detect(&below2, &[], None, 0).is_ok());
    // The frozen features do not fit a tuned detector, nor the other way round.
    let whole_f = frozen.extract(&frames[0].rgb, None, false).unwrap();
    assert!(matches!(model.valid().detect(&whole_f, &[], None, 0), Err(DetectError::InvalidInput(_))));

    let depthwise =
        |m: &DenseCap| -> Vec<f32> { m.heads.tuned[2].depthwise.conv.weight.val().into_data().iter::<f32>().collect() };
    let before = depthwise(&model);
    let mut model = model;
    let cache = cache_frames(&extractor, &frames, false, |_, _| {}).unwrap();
    let report = train(&mut model, &cache, &TrainConfig::short(3), None, |_| {}).unwrap();
    assert!(report.epoch_loss[2] < report.epoch_loss[0], "{:?}", report.epoch_loss);
    let after = depthwise(&model);
    assert!(before.iter().zip(&after).any(|(a, b)| a != b), "the tuned blocks did not train");

    let model = model.valid();
    let dir = std::env::temp_dir().join(format!("densecap-tuned-{}", std::process::id()));
    model.save(&dir).unwrap();
    let loaded = DenseCap::load(&dir, Some(&cfg), &device).unwrap();
    assert_eq!(depthwise(&loaded), after);
    let (a, b) = (model.detect(&below, &[], None, 0).unwrap(), loaded.detect(&below, &[], None, 0).unwrap());
    assert_eq!(a.len(), b.len());
    assert!(a.iter().zip(&b).all(|(x, y)| x.class == y.class && (x.score - y.score).abs() < 1e-5));
    // A fine-tuned model is not the frozen one asked for.
    assert!(matches!(DenseCap::load(&dir, Some(&frozen_cfg), &device), Err(DetectError::ModelMismatch { .. })));
    std::fs::remove_dir_all(&dir).ok();
}

/// Stride-8 features and a separate box branch, trained together (one
/// overfit run for both: CI time).
#[test]
fn stride8_features_and_a_box_branch_train_detect_and_are_checked() {
    let Some(w) = weights() else { return };
    let device = Device::default();
    let mut cfg = config();
    cfg.feature_stride = 8;
    cfg.anchors = scaled_anchors_with_small(SIDE);
    cfg.box_branch = 64;
    let extractor = FeatureExtractor::load(&cfg, &w, &device).unwrap();
    let frames = frames();
    let f = extractor.extract(&frames[0].rgb, None, false).unwrap();
    // 320 × 240: stride 16 gives 20 × 15 cells, stride 8 (40 channels) 40 × 30.
    assert_eq!(f.tensor.dims(), [1, 112, 15, 20]);
    assert_eq!(f.fine.as_ref().map(|t| t.dims()), Some([1, 40, 30, 40]));
    // With stage 4 fine-tuned the stride-8 level is the same backbone output.
    let tuned = FeatureExtractor::load(&DenseCapConfig { tuned_blocks: 3, ..cfg.clone() }, &w, &device).unwrap();
    let ft = tuned.extract(&frames[0].rgb, None, false).unwrap();
    let host = |t: &burn::tensor::Tensor<4>| -> Vec<f32> { t.clone().into_data().try_to_vec().unwrap() };
    assert_eq!(host(f.fine.as_ref().unwrap()), host(ft.fine.as_ref().unwrap()));
    // Stride-8 features do not fit a stride-16 detector, nor the other way round.
    let coarse = DenseCap::new(config(), &device).unwrap();
    assert!(matches!(coarse.detect(&f, &[], None, 0), Err(DetectError::InvalidInput(_))));
    let plain = FeatureExtractor::load(&config(), &w, &device).unwrap().extract(&frames[0].rgb, None, false).unwrap();
    let fine = DenseCap::new(cfg.clone(), &device).unwrap();
    assert!(matches!(fine.detect(&plain, &[], None, 0), Err(DetectError::InvalidInput(_))));

    let cache = cache_frames(&extractor, &frames, true, |_, _| {}).unwrap();
    let mut model = DenseCap::new(cfg.clone(), &device.clone().autodiff()).unwrap();
    let box_fc = |m: &DenseCap| -> Vec<f32> {
        m.heads.head.box_fc.as_ref().unwrap().weight.val().into_data().try_to_vec().unwrap()
    };
    let before = box_fc(&model);
    let mut tc = TrainConfig::short(25);
    tc.lr.base = 2e-4;
    let report = train(&mut model, &cache, &tc, None, |_| {}).unwrap();
    assert!(report.epoch_loss[24] < 0.5 * report.epoch_loss[0], "loss did not fall: {:?}", report.epoch_loss);
    let model = model.valid();
    assert!(before.iter().zip(&box_fc(&model)).any(|(x, y)| x != y), "the box branch did not train");
    let r = evaluate(&extractor, &model, &frames, Classifier::Softmax, |_| Ok(vec![])).unwrap();
    assert!(
        r.uninformed_map > 0.95 && r.f1 > 0.8,
        "overfit mAP {} (informed {}) F1 {}",
        r.uninformed_map,
        r.informed_map,
        r.f1
    );
    assert_eq!(r.proposal_recall.unwrap()[0], 1.0, "proposal recall {:?}", r.proposal_recall);

    // Stride and branch are part of the model: a config with another
    // stride, or without the branch, does not load it.
    let dir = std::env::temp_dir().join(format!("densecap-stride8-{}", std::process::id()));
    model.save(&dir).unwrap();
    let a = model.detect(&f, &[], None, 0).unwrap();
    let b = DenseCap::load(&dir, Some(&cfg), &device).unwrap().detect(&f, &[], None, 0).unwrap();
    assert!(!a.is_empty() && a.len() == b.len());
    assert!(a.iter().zip(&b).all(|(x, y)| {
        x.class == y.class && (x.score - y.score).abs() < 1e-5 && (x.bbox.x0 - y.bbox.x0).abs() < 1e-3
    }));
    let other = DenseCapConfig { feature_stride: 16, ..cfg.clone() };
    let e = DenseCap::load(&dir, Some(&other), &device).unwrap_err();
    assert!(e.to_string().contains("feature stride"), "{e}");
    let e = DenseCap::load(&dir, Some(&DenseCapConfig { box_branch: 0, ..cfg.clone() }), &device).unwrap_err();
    assert!(e.to_string().contains("box branch"), "{e}");
    // A config.json edited to drop the branch no longer fits the weights.
    let mut cfg_json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("config.json")).unwrap()).unwrap();
    cfg_json["box_branch"] = serde_json::json!(0);
    std::fs::write(dir.join("config.json"), cfg_json.to_string()).unwrap();
    assert!(matches!(DenseCap::load(&dir, None, &device), Err(DetectError::ModelMismatch { .. })));
    std::fs::remove_dir_all(&dir).ok();
}

/// The branch's training and model round trip: the stride-8 test above.
#[test]
fn a_separate_box_branch_starts_as_the_shared_head() {
    let Some(w) = weights() else { return };
    let device = Device::default();
    let shared_cfg = DenseCapConfig { box_branch: 0, ..config() };
    let cfg = DenseCapConfig { box_branch: 64, ..shared_cfg.clone() };
    let extractor = FeatureExtractor::load(&cfg, &w, &device).unwrap();
    let f = extractor.extract(&frames()[0].rgb, None, false).unwrap();
    // The branch is drawn after the shared layers and its deltas start at
    // zero: an untrained head with it detects exactly what one without does.
    let shared = DenseCap::new_seeded(shared_cfg.clone(), 7, &device).unwrap();
    let branched = DenseCap::new_seeded(cfg, 7, &device).unwrap();
    assert_eq!(branched.heads.head.box_reg.weight.dims(), [64, 4]);
    let (a, b) = (shared.detect(&f, &[], None, 0).unwrap(), branched.detect(&f, &[], None, 0).unwrap());
    assert!(!a.is_empty() && a.len() == b.len());
    assert!(a.iter().zip(&b).all(|(x, y)| x.class == y.class && x.score == y.score && x.bbox == y.bbox));
    // Wider than the shared layer: refused.
    let wide = DenseCapConfig { box_branch: 4096, ..shared_cfg };
    assert!(matches!(DenseCap::new(wide, &device), Err(DetectError::InvalidConfig { field: "box_branch", .. })));
}
