//! Inference time per 720 × 405 frame (release, `RAYON_NUM_THREADS=2` on
//! the reference machine): the fast default and the faithful configuration.
//!
//! ```text
//! scripts/fetch-weights.sh
//! RAYON_NUM_THREADS=2 cargo run --release -p seg-net --example bench -- --json
//! ```
//! Prints `{"fast_ms", "faithful_ms", "fast_front_ms", "fast_head_ms", …}`
//! (`--context N`: the fast net with another stride-32 context width):
//! medians over `--runs N` (5; the faithful one 2) untrained nets with
//! 39 classes + background on a synthetic frame (the time does not depend on
//! the weights' values).

use std::time::Instant;

use anyhow::{Context, Result};
use burn::tensor::Device;
use clap::Parser;
use rgbd_fusion::RgbImage;
use seg_net::{FrozenFront, SegNet, SegNetConfig};
use serde_json::json;

/// The workspace's one percentile (nearest rank) at one half.
fn median(mut v: Vec<f64>) -> f64 {
    rgbd_fusion::metrics::percentile(&mut v, 0.5)
}

/// Median (total, front, head + upsampling) ms of `runs` runs.
fn time(config: &SegNetConfig, runs: usize, rgb: &RgbImage, hha: &RgbImage) -> Result<(f64, f64, f64)> {
    let device = Device::default();
    let weights = cnn_backbones::default_weights_path(cnn_backbones::EFFICIENTNET_LITE0_FILE);
    let front = FrozenFront::load(config, &weights, &device)
        .with_context(|| format!("loading {} (run scripts/fetch-weights.sh)", weights.display()))?;
    let net = SegNet::new(config.clone(), &device)?.valid();
    let (mut total, mut fr, mut hd) = (vec![], vec![], vec![]);
    for _ in 0..runs + 1 {
        let t = Instant::now();
        let f = front.extract(rgb, Some(hha), false)?;
        let _ = f.tensor.to_data(); // force the lazy work
        let _ = f.context.as_ref().map(|c| c.to_data());
        let t1 = t.elapsed().as_secs_f64() * 1e3;
        let s = net.segment(&f)?;
        std::hint::black_box(&s);
        let t2 = t.elapsed().as_secs_f64() * 1e3;
        total.push(t2);
        fr.push(t1);
        hd.push(t2 - t1);
    }
    // The first run warms caches and allocators: dropped.
    Ok((median(total[1..].to_vec()), median(fr[1..].to_vec()), median(hd[1..].to_vec())))
}

/// Inference time per 720 × 405 frame of the fast and the faithful configuration.
#[derive(Parser)]
struct Args {
    /// Timed runs of the fast configuration after one warm-up (the faithful one a third).
    #[arg(long, value_name = "N", default_value_t = 5)]
    runs: usize,
    /// Width of the fast configuration's stride-32 context projection, 0 for none
    /// (`SegNetConfig::context`; the preset's when absent), for same-run ratios.
    #[arg(long, value_name = "N")]
    context: Option<usize>,
    /// Prints one JSON line.
    #[arg(long)]
    json: bool,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let (json_out, runs) = (args.json, args.runs);
    let (w, h) = (720u32, 405u32);
    let pattern = |seed: u32| {
        let data = (0..w * h)
            .flat_map(|i| {
                let (x, y) = (i % w, i / w);
                [((x * 7 + seed) % 256) as u8, ((y * 5) % 256) as u8, (((x ^ y) + seed) % 256) as u8]
            })
            .collect();
        RgbImage::from_vec(w, h, data)
    };
    let (rgb, hha) = (pattern(0)?, pattern(91)?);
    let classes: Vec<String> = (0..39).map(|i| format!("object_{i}")).collect();
    let mut fast_config = SegNetConfig::fast(classes.clone());
    fast_config.context = args.context.unwrap_or(fast_config.context);
    let fast = time(&fast_config, runs, &rgb, &hha)?;
    let faithful = time(&SegNetConfig::faithful(classes), runs.div_ceil(3).max(1), &rgb, &hha)?;
    let out = json!({
        "fast_ms": fast.0, "fast_front_ms": fast.1, "fast_head_ms": fast.2,
        "faithful_ms": faithful.0, "faithful_front_ms": faithful.1, "faithful_head_ms": faithful.2,
        "size": [w, h], "runs": runs, "fast_context": fast_config.context,
    });
    if json_out {
        println!("{out}")
    } else {
        println!("{}", serde_json::to_string_pretty(&out)?)
    }
    Ok(())
}
