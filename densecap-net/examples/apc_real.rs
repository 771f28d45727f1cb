//! Trains the detector on labelled toolbox-layout frames and tests it on
//! others (the shared real APC 2016 bin by default), printing every figure.
//!
//! ```text
//! scripts/fetch-weights.sh
//! cargo run --release -p densecap-net --example apc_real -- \
//!     --train ../shared/data/apc2016-shelf-bin-b --train-frames 0-6 \
//!     --test ../shared/data/apc2016-shelf-bin-b --test-frames 7-9 --json
//! ```
//! Prints `{"train_frames", "test_frames", "informed_map", "uninformed_map",
//! "f1", "coco_ap50", "train_s", "ms_per_image", "diagnosis", …}`
//! (`diagnosis`: the share of test objects some box the head saw, RPN plus
//! external proposals, overlaps at IoU ≥ 0.5 and ≥ 0.7 (`proposal_recall_50`,
//! `_70`), the share some detection of any class covers at IoU ≥ 0.5, the
//! share of those whose best-scoring covering detection has the right class,
//! the informed AP per class). `--help` lists the options (epochs, depth
//! variants, stride, fine-tuned blocks, saving and loading models, COCO
//! output, …).

mod common;

use std::ops::Range;
use std::path::PathBuf;

use anyhow::Result;
use clap::Parser;
use densecap_net::data::{load_toolbox_frames, read_class_list};

/// Trains the detector on labelled toolbox-layout frames and tests it on others.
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
    let o = &a.common;
    let class_file = a.classes.unwrap_or_else(|| common::shared_data().join("apc2016-objects.tsv"));
    let classes = read_class_list(&class_file)?;
    let hha = o.config(classes.clone()).depth.needs_hha();
    let train_set = load_toolbox_frames(&a.train, &classes, a.train_frames, hha, 0)?;
    let test_set = load_toolbox_frames(&a.test, &classes, a.test_frames, hha, 1_000_000)?;
    let report = common::run(o, classes, &train_set, &test_set)?;
    common::print(o, &report)
}
