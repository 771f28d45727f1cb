//! Trains the detector on labelled toolbox-layout frames and tests it on
//! others (the shared real APC 2016 bin by default), printing every figure.
//!
//! ```text
//! scripts/fetch-weights.sh
//! cargo run --release -p densecap-net --example apc_real -- \
//!     --train ../shared/data/apc2016-shelf-bin-b --train-frames 0-6 \
//!     --test ../shared/data/apc2016-shelf-bin-b --test-frames 7-9 --json
//! ```
//! Options: `--epochs N` (default 30), `--classes FILE` (default the shared
//! `apc2016-objects.tsv`), `--coco-out DIR` (writes `gt.json`, `dets.json`),
//! `--model-out DIR` (saves the trained model), `--weights FILE`,
//! `--hha-concat`, `--hha-cnn`, `--external-proposals`, `--no-flips`, `--seed S`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use burn::tensor::Device;
use densecap_net::data::{load_toolbox_frames, read_class_list};
use densecap_net::eval::{cache_frames, evaluate, external_proposals};
use densecap_net::{DenseCap, DenseCapConfig, FeatureExtractor, TrainConfig, coco, train};

struct Args {
    train: PathBuf,
    test: PathBuf,
    train_frames: Option<std::ops::Range<usize>>,
    test_frames: Option<std::ops::Range<usize>>,
    coco_out: Option<PathBuf>,
    model_out: Option<PathBuf>,
    classes: Option<PathBuf>,
    weights: Option<PathBuf>,
    epochs: usize,
    seed: u64,
    json: bool,
    flips: bool,
    hha_concat: bool,
    hha_cnn: bool,
    external: bool,
}

fn range(s: &str) -> Result<std::ops::Range<usize>> {
    let (a, b) = s.split_once('-').with_context(|| format!("frame range {s}: expected A-B"))?;
    let (a, b): (usize, usize) = (a.parse()?, b.parse()?);
    if b < a {
        bail!("frame range {s} is empty");
    }
    Ok(a..b + 1)
}

fn parse() -> Result<Args> {
    let mut a = Args {
        train: PathBuf::new(),
        test: PathBuf::new(),
        train_frames: None,
        test_frames: None,
        coco_out: None,
        model_out: None,
        classes: None,
        weights: None,
        epochs: 30,
        seed: 1,
        json: false,
        flips: true,
        hha_concat: false,
        hha_cnn: false,
        external: false,
    };
    let mut it = std::env::args().skip(1);
    while let Some(k) = it.next() {
        let mut v = || it.next().with_context(|| format!("{k} needs a value"));
        match k.as_str() {
            "--train" => a.train = v()?.into(),
            "--test" => a.test = v()?.into(),
            "--train-frames" => a.train_frames = Some(range(&v()?)?),
            "--test-frames" => a.test_frames = Some(range(&v()?)?),
            "--coco-out" => a.coco_out = Some(v()?.into()),
            "--model-out" => a.model_out = Some(v()?.into()),
            "--classes" => a.classes = Some(v()?.into()),
            "--weights" => a.weights = Some(v()?.into()),
            "--epochs" => a.epochs = v()?.parse()?,
            "--seed" => a.seed = v()?.parse()?,
            "--json" => a.json = true,
            "--no-flips" => a.flips = false,
            "--hha-concat" => a.hha_concat = true,
            "--hha-cnn" => a.hha_cnn = true,
            "--external-proposals" => a.external = true,
            other => bail!("unknown option {other}"),
        }
    }
    if a.train.as_os_str().is_empty() || a.test.as_os_str().is_empty() {
        bail!("--train DIR and --test DIR are required");
    }
    Ok(a)
}

fn shared_data() -> PathBuf {
    std::env::var_os("CLUTTER_SHARED_DATA").map(PathBuf::from).unwrap_or_else(|| PathBuf::from("../shared/data"))
}

fn main() -> Result<()> {
    let a = parse()?;
    let class_file = a.classes.clone().unwrap_or_else(|| shared_data().join("apc2016-objects.tsv"));
    let classes = read_class_list(&class_file)?;
    let mut config = DenseCapConfig::fast(classes.clone());
    config.depth.hha_concat = a.hha_concat;
    config.depth.hha_cnn = a.hha_cnn;
    config.depth.external_proposals = a.external;
    let hha = config.depth.needs_hha();
    let train_set = load_toolbox_frames(&a.train, &classes, a.train_frames.clone(), hha, 0)?;
    let test_set = load_toolbox_frames(&a.test, &classes, a.test_frames.clone(), hha, 1_000_000)?;
    if train_set.is_empty() || test_set.is_empty() {
        bail!("need labelled frames in both sets (train {}, test {})", train_set.len(), test_set.len());
    }
    let device = Device::default();
    let weights = a
        .weights
        .clone()
        .unwrap_or_else(|| cnn_backbones::default_weights_path(cnn_backbones::EFFICIENTNET_LITE0_FILE));
    let extractor = FeatureExtractor::load(&config, &weights, &device)
        .with_context(|| format!("loading {} (run scripts/fetch-weights.sh)", weights.display()))?;
    let start = Instant::now();
    let cache = cache_frames(&extractor, &train_set, a.flips, |_, _| {})?;
    let cache_s = start.elapsed().as_secs_f64();
    let mut model = DenseCap::new(config.clone(), &device.clone().autodiff())?;
    let mut tc = TrainConfig::short(a.epochs);
    tc.flips = a.flips;
    tc.seed = a.seed;
    let report = train::train(&mut model, &cache, &tc, None, |p| {
        if !a.json && p.step == p.steps {
            eprintln!("epoch {} loss {:.4} lr {:.2e}", p.epoch, p.loss, p.lr);
        }
    })?;
    let train_s = start.elapsed().as_secs_f64();
    let model = model.valid();
    if let Some(dir) = &a.model_out {
        model.save(dir)?;
    }
    let scene = rgbd_fusion::datasets::apc::ApcScene::open(&a.test)?;
    let result = evaluate(&extractor, &model, &test_set, |f| {
        let cam = scene.color_intrinsics(f.rgb.width(), f.rgb.height())?;
        external_proposals(f, &cam)
    })?;
    if let Some(dir) = &a.coco_out {
        std::fs::create_dir_all(dir)?;
        let images: Vec<coco::CocoImage> =
            test_set.iter().map(|f| (f.image_id, f.rgb.width(), f.rgb.height(), format!("{}.color.png", f.name))).collect();
        let gts: Vec<_> = test_set.iter().flat_map(|f| f.ground_truth()).collect();
        coco::write_ground_truth(dir.join("gt.json"), &images, &gts, &classes)?;
        coco::write_detections(dir.join("dets.json"), &result.detections)?;
    }
    let epoch_s = report.epoch_seconds.iter().sum::<f64>() / report.epoch_seconds.len().max(1) as f64;
    let out = serde_json::json!({
        "train_frames": train_set.len(), "test_frames": test_set.len(),
        "informed_map": result.informed_map, "uninformed_map": result.uninformed_map,
        "f1": result.f1, "coco_ap50": result.coco_ap50, "train_s": train_s, "ms_per_image": result.ms_per_image,
        "informed_map_released": result.informed_map_released, "uninformed_map_released": result.uninformed_map_released,
        "f1_coverage": result.f1_coverage, "feature_cache_s": cache_s, "epoch_s": epoch_s, "epochs": a.epochs,
        "final_loss": report.epoch_loss.last(),
    });
    if a.json {
        println!("{out}");
    } else {
        println!("{}", serde_json::to_string_pretty(&out)?);
    }
    Ok(())
}
