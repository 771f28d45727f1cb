//! Trains the segmenter on labelled toolbox-layout frames and tests it on
//! others (the shared real APC 2016 bin by default), printing every figure.
//!
//! ```text
//! scripts/fetch-weights.sh
//! cargo run --release -p seg-net --example apc_real -- \
//!     --train ../shared/data/apc2016-shelf-bin-b --train-frames 0-6 \
//!     --test ../shared/data/apc2016-shelf-bin-b --test-frames 7-9 [--with-detector] --json
//! ```
//! Prints `{"train_frames", "test_frames", "pixel_f1", "per_object", "iou",
//! "train_s", "ms_per_image", "uninformed", …}` (pixel_f1: the released
//! code's mean F1 over the objects present, informed; `frames_per_object`:
//! the test frames behind each object's F1). With
//! `--with-detector` densecap-net is trained on the same frames, the test
//! frames use the combination (paper rule; the released and competition
//! rules under `"combined"`): every top-level figure (`pixel_f1`,
//! `per_object`, `iou`, `dataset_f1`, `uninformed`) is the combination's, and
//! segmentation alone is added as `pixel_f1_seg_only`, `per_object_seg_only`,
//! `iou_seg_only`, `dataset_f1_seg_only`, `uninformed_seg_only`.
//! `--help` lists the options (presets, depth encodings, fine-tuned blocks,
//! saving and loading the segmenter, combining with a saved detector, …).

mod common;

use std::ops::Range;
use std::path::PathBuf;

use anyhow::Result;
use clap::Parser;

/// Trains the segmenter on labelled toolbox-layout frames and tests it on others.
#[derive(Parser)]
struct Args {
    /// Toolbox-layout folder to train on.
    #[arg(long, value_name = "DIR")]
    train: PathBuf,
    /// Toolbox-layout folder to test on.
    #[arg(long, value_name = "DIR")]
    test: PathBuf,
    /// Training frames `A-B` (inclusive; default every labelled frame).
    #[arg(long, value_name = "A-B", value_parser = common::range)]
    train_frames: Option<Range<usize>>,
    /// Test frames `A-B` (inclusive; default every labelled frame).
    #[arg(long, value_name = "A-B", value_parser = common::range)]
    test_frames: Option<Range<usize>>,
    /// Class list (default the shared `apc2016-objects.tsv`).
    #[arg(long, value_name = "FILE")]
    classes: Option<PathBuf>,
    #[command(flatten)]
    common: common::Options,
}

fn main() -> Result<()> {
    let a = Args::parse();
    let class_file = a.classes.unwrap_or_else(|| common::shared_data().join("apc2016-objects.tsv"));
    let classes = densecap_net::data::read_class_list(&class_file)?;
    let train = [(a.train, a.train_frames)];
    let test = [(a.test, a.test_frames)];
    let report = common::run(&a.common, classes, &train, &test)?;
    common::print(&a.common, &report)
}
