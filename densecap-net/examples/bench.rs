//! Inference time of the detector at 720 × 405 (release, medians): the
//! backbone, the RPN with its NMS, the recognition head with the final NMS.
//!
//! ```text
//! scripts/fetch-weights.sh
//! RAYON_NUM_THREADS=2 cargo run --release -p densecap-net --example bench -- --json [--runs 7] [--classes 39] [--proposals N] [--tune-blocks N] [--stride 8] [--small-anchors] [--refine-passes N] [--box-branch N] [--flip-test]
//! ```
//! With `--tune-blocks N` the last N backbone blocks belong to the trained
//! part (`DenseCapConfig::tuned_blocks`): "backbone" is then the frozen part
//! below them and the tuned blocks count in the RPN's and the head's time.
//! `--stride 8` runs RPN and RoI sampling on stride-8 features
//! (`DenseCapConfig::feature_stride`), `--small-anchors` adds one anchor
//! octave below DenseCap's.
//! The heads are freshly initialised (the cost does not depend on the
//! weights); a textured synthetic image stands in for a frame.

use std::time::Instant;

use anyhow::{Context, Result};
use burn::tensor::Device;
use clap::Parser;
use densecap_net::{DenseCap, DenseCapConfig, FeatureExtractor};
use rgbd_fusion::RgbImage;

/// Inference time of the detector at 720 × 405 with fresh heads.
#[derive(Parser)]
struct Args {
    /// Timed runs after one warm-up.
    #[arg(long, value_name = "N", default_value_t = 7)]
    runs: usize,
    /// Object classes of the head.
    #[arg(long, value_name = "N", default_value_t = 39)]
    classes: usize,
    /// Proposals into the head (default `DenseCapConfig::fast`'s).
    #[arg(long, value_name = "N")]
    proposals: Option<usize>,
    /// Backbone blocks counted in the trained part (`DenseCapConfig::tuned_blocks`).
    #[arg(long, value_name = "N", default_value_t = 0)]
    tune_blocks: usize,
    /// RPN and RoI sampling stride, 8 or 16.
    #[arg(long, value_name = "8|16", default_value_t = densecap_net::config::FEATURE_STRIDE)]
    stride: usize,
    /// One anchor octave below DenseCap's.
    #[arg(long)]
    small_anchors: bool,
    /// Box refinements by the head, 1–4 (`InferenceParams::refine_passes`; each pass past the first counts in the head's time).
    #[arg(long, value_name = "N", default_value_t = 1)]
    refine_passes: usize,
    /// Width of the head's box branch, 0 for none (`DenseCapConfig::box_branch`; `fast`'s when absent).
    #[arg(long, value_name = "N")]
    box_branch: Option<usize>,
    /// Test-time flip (`InferenceParams::flip_test`): every stage runs on the image and its mirror.
    #[arg(long)]
    flip_test: bool,
    /// Prints one JSON object.
    #[arg(long)]
    json: bool,
}

/// The workspace's one percentile (nearest rank) at one half.
fn median(mut v: Vec<f64>) -> f64 {
    rgbd_fusion::metrics::percentile(&mut v, 0.5)
}

fn main() -> Result<()> {
    let args = Args::parse();
    let runs = args.runs;
    let mut config = DenseCapConfig::fast((0..args.classes).map(|i| format!("class{i}")).collect());
    config.inference.proposals = args.proposals.unwrap_or(config.inference.proposals);
    config.tuned_blocks = args.tune_blocks;
    config.feature_stride = args.stride;
    config.inference.refine_passes = args.refine_passes;
    config.inference.flip_test = args.flip_test;
    config.box_branch = args.box_branch.unwrap_or(config.box_branch);
    if args.small_anchors {
        config = config.with_small_anchors();
    }
    let device = Device::default();
    let weights = cnn_backbones::default_weights_path(cnn_backbones::EFFICIENTNET_LITE0_FILE);
    let extractor = FeatureExtractor::load(&config, &weights, &device)
        .context("loading the weights (run scripts/fetch-weights.sh)")?;
    let model = DenseCap::from_pretrained(&extractor, densecap_net::detector::INIT_SEED, &device)?;
    let mut img = RgbImage::new_black(720, 405);
    for (i, p) in img.as_raw_mut().iter_mut().enumerate() {
        *p = ((i * 37) % 251) as u8;
    }
    let (mut total, mut backbone, mut rpn, mut head) = (vec![], vec![], vec![], vec![]);
    for run in 0..=runs {
        let t0 = Instant::now();
        let views = extractor.extract_views(&img, None, model.config.inference.flip_test)?;
        views.iter().for_each(|f| drop(f.tensor.to_data()));
        let t1 = Instant::now();
        let mut props = Vec::new();
        for f in &views {
            props.extend(model.proposals(f)?);
        }
        let t2 = Instant::now();
        let dets = model.detect_views(&views, &[], None, 0)?;
        let t3 = Instant::now();
        if run == 0 {
            eprintln!("{} proposals, {} detections (warm-up)", props.len(), dets.len());
            continue;
        }
        let ms = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e3;
        backbone.push(ms(t0, t1));
        rpn.push(ms(t1, t2));
        // detect_views() runs the RPN again before the head.
        head.push((ms(t2, t3) - ms(t1, t2)).max(0.0));
        total.push(ms(t0, t1) + ms(t2, t3));
    }
    let threads = std::env::var("RAYON_NUM_THREADS").unwrap_or_else(|_| "default".into());
    let out = serde_json::json!({
        "ms_720x405": median(total), "backbone_ms": median(backbone), "rpn_ms": median(rpn), "head_ms": median(head),
        "runs": runs, "threads": threads, "tuned_blocks": model.config.tuned_blocks,
        "feature_stride": model.config.feature_stride, "anchors": model.config.anchors.len(),
        "refine_passes": model.config.inference.refine_passes, "box_branch": model.config.box_branch,
        "flip_test": model.config.inference.flip_test,
    });
    if args.json {
        println!("{out}");
    } else {
        println!("{}", serde_json::to_string_pretty(&out)?);
    }
    Ok(())
}
