//! EfficientNet-Lite0 golden check: runs the pretrained network on every
//! `NAME_224.png` of a folder and compares with `logits.json`.
//!
//! ```text
//! scripts/fetch-weights.sh
//! cargo run --release -p cnn-backbones --example golden -- --data ../shared/data/effnet-lite0-golden --json
//! ```
//! Options: `--weights FILE` (default: the cache folder), `--runs N` timing runs.

use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::tensor::{Device, Tensor};
use cnn_backbones::{Backbone, EfficientNetConfig, EfficientNetLite0, default_weights_path};

fn read_rgb(path: &Path) -> Result<(Vec<u8>, usize, usize), String> {
    let at = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let open = || image::ImageReader::open(path).and_then(|r| r.with_guessed_format()).map_err(|e| at(&e));
    // The golden images are 224 × 224: any other header size is refused
    // before its buffer is allocated.
    let (hw, hh) = open()?.into_dimensions().map_err(|e| at(&e))?;
    if (hw, hh) != (224, 224) {
        return Err(format!("{}: {hw} × {hh} image, the golden set is 224 × 224", path.display()));
    }
    let rgb = open()?.decode().map_err(|e| at(&e))?.to_rgb8();
    Ok((rgb.into_raw(), 224, 224))
}

fn top5(v: &[f32]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[b].total_cmp(&v[a]));
    idx.truncate(5);
    idx
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |name: &str| args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned();
    let data = PathBuf::from(arg("--data").ok_or("usage: golden --data DIR [--weights FILE] [--runs N] [--json]")?);
    let weights = arg("--weights")
        .map(PathBuf::from)
        .unwrap_or_else(|| default_weights_path(cnn_backbones::EFFICIENTNET_LITE0_FILE));
    let runs: usize = arg("--runs").map(|r| r.parse()).transpose()?.unwrap_or(5);
    let json = args.iter().any(|a| a == "--json");
    if !weights.exists() {
        return Err(format!("weights not found at {} (run scripts/fetch-weights.sh)", weights.display()).into());
    }
    let device = Device::default();
    let net = EfficientNetLite0::load(&weights, EfficientNetConfig::default(), &device)?;
    let reference: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(data.join("logits.json"))?)?;
    let reference = reference.as_object().ok_or("logits.json is not an object")?;
    let (mut all_match, mut max_err, mut first_input) = (true, 0f32, None::<Tensor<4>>);
    let mut names: Vec<&String> = reference.keys().collect();
    names.sort();
    if names.is_empty() {
        return Err(format!("{}: lists no image, nothing to compare", data.join("logits.json").display()).into());
    }
    for name in &names {
        let (rgb, w, h) = read_rgb(&data.join(format!("{name}_224.png")))?;
        let x = net.normalization().image_to_tensor(&rgb, w, h, &device)?;
        first_input.get_or_insert_with(|| x.clone());
        let logits: Vec<f32> = net.logits(x)?.into_data().try_to_vec().map_err(|e| format!("{e:?}"))?;
        let want: Vec<f32> = reference[name.as_str()]["logits"]
            .as_array()
            .ok_or("missing logits")?
            .iter()
            .map(|v| v.as_f64().unwrap_or(f64::NAN) as f32)
            .collect();
        if want.len() != logits.len() {
            return Err(format!("{name}: {} reference logits, network gives {}", want.len(), logits.len()).into());
        }
        // A NaN would vanish from the maximum below and make the comparison vacuous.
        if let Some(i) = want.iter().position(|v| !v.is_finite()) {
            return Err(format!("{name}: reference logit {i} is not a finite number").into());
        }
        if let Some(i) = logits.iter().position(|v| !v.is_finite()) {
            return Err(format!("{name}: the network's logit {i} is {}", logits[i]).into());
        }
        let err = logits.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0f32, f32::max);
        let same = top5(&logits) == top5(&want);
        all_match &= same;
        max_err = max_err.max(err);
        if !json {
            println!("{name}: top5 {:?} (reference {:?}), max |Δlogit| {err:.2e}", top5(&logits), top5(&want));
        }
    }
    // Timing at 224 × 224 (the first image), median over `runs`.
    let mut ms = Vec::new();
    if let Some(x) = first_input {
        let _ = net.logits(x.clone())?.into_data();
        for _ in 0..runs.max(1) {
            let t = Instant::now();
            let _ = net.logits(x.clone())?.into_data();
            ms.push(t.elapsed().as_secs_f64() * 1e3);
        }
    }
    ms.sort_by(f64::total_cmp);
    let median = ms.get(ms.len() / 2).copied().unwrap_or(f64::NAN);
    if json {
        println!(
            "{{\"images\": {}, \"top5_match\": {all_match}, \"max_abs_logit_err\": {max_err:.3e}, \"ms_224\": {median:.2}}}",
            names.len()
        );
    } else {
        println!(
            "images {}, top-5 match {all_match}, max |Δlogit| {max_err:.3e}, {median:.2} ms at 224×224",
            names.len()
        );
    }
    Ok(())
}
