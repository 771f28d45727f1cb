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
//! code's mean F1 over the objects present, informed). With
//! `--with-detector` densecap-net is trained on the same frames, the test
//! frames use the combination (paper rule; the released and competition
//! rules under `"combined"`): every top-level figure (`pixel_f1`,
//! `per_object`, `iou`, `dataset_f1`, `uninformed`) is the combination's, and
//! segmentation alone is added as `pixel_f1_seg_only`, `per_object_seg_only`,
//! `iou_seg_only`, `dataset_f1_seg_only`, `uninformed_seg_only`.
//! Options: `--epochs N` (20), `--detector-epochs N` (30), `--preset
//! fast|faithful|disaster`, `--depth hha|raw|none`, `--tune-blocks N` (the
//! last N front blocks fine-tuned with the head, 0–6; 0), `--lr X`, `--no-fill`
//! (HHA of the unfilled depth), `--no-flips`, `--seed S`, `--classes FILE`
//! (default the shared `apc2016-objects.tsv`), `--model-out DIR`, `--draw
//! DIR`, `--weights FILE`; `--load-model DIR` evaluates a saved segmenter
//! (its config must equal the one the flags ask for) instead of training
//! one, and `--detector-model DIR` (implies `--with-detector`) combines with
//! a saved densecap-net model (colour only, this data set's classes, e.g.
//! from its `scene_sim_eval --model-out`) instead of training one.

mod common;

use anyhow::{Context, Result};

fn main() -> Result<()> {
    let (o, rest) = common::Options::parse(&["--train", "--test", "--train-frames", "--test-frames", "--classes"])?;
    let get = |k: &str| rest.iter().find(|(f, _)| f == k).map(|(_, v)| v.clone());
    let train = get("--train").context("--train DIR is required")?;
    let test = get("--test").context("--test DIR is required")?;
    let frames = |k| get(k).map(|s| common::range(&s)).transpose();
    let class_file =
        get("--classes").map(Into::into).unwrap_or_else(|| common::shared_data().join("apc2016-objects.tsv"));
    let classes = densecap_net::data::read_class_list(&class_file)?;
    let train = [(train.into(), frames("--train-frames")?)];
    let test = [(test.into(), frames("--test-frames")?)];
    let report = common::run(&o, classes, &train, &test)?;
    common::print(&o, &report)
}
