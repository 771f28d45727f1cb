//! Throughput of the TGV solver against the machine's memory bandwidth, and
//! a 640 × 480 SR300-like inpainting case.
//!
//! ```sh
//! cargo run --release -p tgv-upsample --example speed -- --json
//! ```
//!
//! - `pixel_iterations_per_s`: full-resolution iterations on a 1376 × 1088
//!   problem (per-iteration time from the difference of two runs, so setup
//!   is excluded), median of `--repeats`.
//! - `triad_gb_s`: a STREAM-style triad `a = b + s·c` (rayon, all threads)
//!   over the same number of bytes one TGV iteration moves (40 f32 per
//!   pixel: the arrays each sweep reads and writes).
//! - `tgv_gb_s` and `ratio_triad_over_tgv`: the TGV iteration's effective
//!   bandwidth and how far it is from the memory-bound rate (1 = at it).
//! - `inpaint_ms`, `inpaint_rmse_m`, `inpaint_iterations`: a 640 × 480
//!   scene-sim shelf frame (exact depth of the SR300 colour camera set to
//!   640 × 480, grey guide from its colour image) with 40 % of the pixels
//!   missing in blobs, filled with the default parameters; the same for a
//!   synthetic frame (planes, a box, a step) as `synthetic_*`.

use std::time::Instant;

use clap::Parser;
use rayon::prelude::*;
use tgv_upsample::{Plane, TgvParams, tgv_upsample};

#[derive(Parser)]
struct Args {
    /// Repetitions for medians.
    #[arg(long, default_value_t = 5)]
    repeats: usize,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Pyramid levels for the inpainting case.
    #[arg(long, default_value_t = TgvParams::default().pyramid_levels)]
    inpaint_levels: usize,
    /// Coarse iterations for the inpainting case.
    #[arg(long, default_value_t = TgvParams::default().coarse_iterations)]
    inpaint_coarse: usize,
    /// Skip the throughput measurement.
    #[arg(long)]
    inpaint_only: bool,
    /// Range σ of the guided upsampling between pyramid levels (0 = bilinear).
    #[arg(long, default_value_t = TgvParams::default().level_guide_sigma)]
    level_guide_sigma: f32,
    /// Write the inpainting cases (truth, input, result) as 16-bit
    /// millimetre PNGs into this folder.
    #[arg(long)]
    save: Option<std::path::PathBuf>,
}

/// The workspace's one percentile (nearest rank) at one half.
fn median(mut v: Vec<f64>) -> f64 {
    rgbd_fusion::metrics::percentile(&mut v, 0.5)
}

/// Bytes one TGV iteration reads and writes per pixel (20 f32 per sweep).
const TGV_BYTES_PER_PIXEL: f64 = 40.0 * 4.0;

fn synthetic_scene(w: usize, h: usize) -> (Plane, Plane) {
    // Depth: a back wall tilted in x, a box in front, a floor step.
    let depth = Plane::from_fn(w, h, |x, y| {
        let (fx, fy) = (x as f32 / w as f32, y as f32 / h as f32);
        if (0.3..0.6).contains(&fx) && (0.35..0.75).contains(&fy) {
            0.55 + 0.05 * fy
        } else if fy > 0.8 {
            0.7
        } else {
            0.9 + 0.2 * fx
        }
    });
    // Guide: textured regions whose boundaries coincide with depth edges.
    let guide = Plane::from_fn(w, h, |x, y| {
        let d = depth.at(x, y);
        let tex = 0.05 * (((x / 7) + (y / 5)) % 2) as f32;
        (d - 0.5).abs() * 0.8 + tex
    });
    (depth, guide)
}

/// A scene-sim shelf frame seen by the upper SR300 with its colour camera
/// set to `w × h` (square pixels, the same horizontal field of view; not
/// `CameraIntrinsics::scaled`, which would keep the 16:9 view and squash the
/// pixels): exact depth (0 where the view has no surface, about 13 % of
/// this frame) and the grey guide.
fn scene_sim_frame(w: usize, h: usize) -> (Plane, Plane) {
    use scene_sim::render::{Rig, render, sample_view};
    use scene_sim::scene::{Scene, SceneKind};
    let mut rig = Rig::dual_sr300(scene_sim::sensor::SensorParams::ideal());
    rig.units.truncate(1);
    let c = &rig.units[0].color;
    let s = w as f64 / c.width() as f64;
    rig.units[0].color = rgbd_fusion::CameraIntrinsics::new(
        c.fx() * s,
        c.fy() * s,
        (w as f64 - 1.0) / 2.0,
        (h as f64 - 1.0) / 2.0,
        w as u32,
        h as u32,
    )
    .expect("valid intrinsics");
    let scene = Scene::generate(SceneKind::Shelf, 3);
    let frame = render(&scene, &rig, &sample_view(&scene, 3), 3);
    let u = &frame.units[0];
    let depth = Plane::new(w, h, u.depth_exact_color.as_slice().to_vec()).expect("size");
    let grey = u.color.luma_unit();
    (depth, Plane::new(w, h, grey).expect("size"))
}

/// A depth plane (m) as a 16-bit PNG in millimetres.
fn save_mm_png(path: &std::path::Path, p: &Plane) {
    std::fs::create_dir_all(path.parent().unwrap_or(std::path::Path::new("."))).expect("create folder");
    let mm: Vec<u16> = p.as_slice().iter().map(|v| (v * 1000.0).round().clamp(0.0, 65535.0) as u16).collect();
    let png = rgbd_fusion::io::encode_gray16_png(p.width() as u32, p.height() as u32, &mm).expect("encode png");
    std::fs::write(path, png).expect("write png");
}

fn blob_mask(w: usize, h: usize, missing: f64) -> Plane {
    // Deterministic blobs until the missing fraction is reached.
    let mut mask = vec![1.0f32; w * h];
    let mut s = 12345u64;
    let mut rnd = move || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 33) as f64 / (1u64 << 31) as f64
    };
    let mut holes = 0usize;
    while (holes as f64) < missing * (w * h) as f64 {
        let (cx, cy, r) = (rnd() * w as f64, rnd() * h as f64, 4.0 + rnd() * 22.0);
        let (x0, x1) = ((cx - r).max(0.0) as usize, ((cx + r) as usize).min(w - 1));
        let (y0, y1) = ((cy - r).max(0.0) as usize, ((cy + r) as usize).min(h - 1));
        for y in y0..=y1 {
            for x in x0..=x1 {
                let i = y * w + x;
                if ((x as f64 - cx).powi(2) + (y as f64 - cy).powi(2)) < r * r && mask[i] > 0.0 {
                    mask[i] = 0.0;
                    holes += 1;
                }
            }
        }
    }
    Plane::new(w, h, mask).expect("size")
}

fn main() {
    let args = Args::parse();
    // 1. Throughput on 1376 × 1088.
    let (w, h) = (1376, 1088);
    let (depth, guide) = synthetic_scene(w, h);
    let weight = Plane::from_fn(w, h, |x, y| if x % 4 == 1 && y % 4 == 1 { 1.0 } else { 0.0 });
    let run = |its: usize| {
        let p = TgvParams {
            pyramid_levels: 0,
            max_iterations: its,
            tolerance: 0.0,
            min_iterations: 0,
            ..Default::default()
        };
        let t = Instant::now();
        let _ = tgv_upsample(&depth, &weight, &guide, &p).expect("valid input");
        t.elapsed().as_secs_f64()
    };
    let mut per_it = vec![f64::NAN];
    for _ in 0..if args.inpaint_only { 0 } else { args.repeats } {
        let (a, b) = (run(10), run(60));
        per_it.push((b - a) / 50.0);
    }
    let s_per_it = median(per_it);
    let px_it_s = (w * h) as f64 / s_per_it;
    let tgv_gb_s = TGV_BYTES_PER_PIXEL * (w * h) as f64 / s_per_it / 1e9;

    // 2. STREAM triad over the same bytes: 12 B per element (2 reads, 1 write).
    let n = (TGV_BYTES_PER_PIXEL * (w * h) as f64 / 12.0) as usize;
    let b = vec![1.0f32; n];
    let c = vec![2.0f32; n];
    let mut a = vec![0.0f32; n];
    let mut triad = Vec::new();
    for _ in 0..if args.inpaint_only { 1 } else { args.repeats.max(3) } {
        let t = Instant::now();
        a.par_chunks_mut(1 << 16).zip(b.par_chunks(1 << 16)).zip(c.par_chunks(1 << 16)).for_each(|((a, b), c)| {
            for i in 0..a.len() {
                a[i] = b[i] + 3.0 * c[i];
            }
        });
        triad.push(t.elapsed().as_secs_f64());
    }
    std::hint::black_box(&a);
    let triad_gb_s = 12.0 * n as f64 / median(triad) / 1e9;

    // 3. SR300-like inpainting, 640 × 480, 40 % missing in blobs.
    let (w2, h2) = (640, 480);
    let mask = blob_mask(w2, h2, 0.4);
    let missing = mask.as_slice().iter().filter(|&&m| m == 0.0).count() as f64 / (w2 * h2) as f64;
    let p = TgvParams {
        pyramid_levels: args.inpaint_levels,
        coarse_iterations: args.inpaint_coarse,
        level_guide_sigma: args.level_guide_sigma,
        ..Default::default()
    };
    // Pixels without true depth (the scene-sim view sees past the shelf at
    // its bottom) get no data and no error.
    let inpaint = |name: &str, depth: &Plane, guide: &Plane| {
        let weight = Plane::from_fn(w2, h2, |x, y| if depth.at(x, y) > 0.0 { mask.at(x, y) } else { 0.0 });
        let mut times = Vec::new();
        let mut last = None;
        for _ in 0..args.repeats {
            let t = Instant::now();
            let r = tgv_upsample(depth, &weight, guide, &p).expect("valid input");
            times.push(t.elapsed().as_secs_f64() * 1e3);
            last = Some(r);
        }
        let (out, rep) = last.expect("at least one repeat");
        if let Some(dir) = &args.save {
            let input = Plane::from_fn(w2, h2, |x, y| depth.at(x, y) * weight.at(x, y));
            for (what, p) in [("truth", depth), ("input", &input), ("filled", &out)] {
                save_mm_png(&dir.join(format!("inpaint_{name}_{what}.png")), p);
            }
        }
        let (mut se, mut n) = (0.0f64, 0usize);
        for (o, d) in out.as_slice().iter().zip(depth.as_slice()) {
            if *d > 0.0 {
                se += ((o - d) as f64).powi(2);
                n += 1;
            }
        }
        (median(times), rep, (se / n.max(1) as f64).sqrt())
    };
    let (d_sim, g_sim) = scene_sim_frame(w2, h2);
    let (sim_ms, sim_rep, sim_rmse) = inpaint("scene_sim", &d_sim, &g_sim);
    let (d2, g2) = synthetic_scene(w2, h2);
    let (syn_ms, syn_rep, syn_rmse) = inpaint("synthetic", &d2, &g2);
    let json = serde_json::json!({
        "threads": rayon::current_num_threads(),
        "pixel_iterations_per_s": px_it_s,
        "ms_per_iteration_1376x1088": s_per_it * 1e3,
        "tgv_gb_s": tgv_gb_s,
        "triad_gb_s": triad_gb_s,
        "ratio_triad_over_tgv": triad_gb_s / tgv_gb_s,
        "inpaint_missing_fraction": missing,
        "inpaint_ms": sim_ms,
        "inpaint_iterations": sim_rep.iterations,
        "inpaint_coarse_iterations": sim_rep.coarse_iterations,
        "inpaint_rmse_m": sim_rmse,
        "synthetic_inpaint_ms": syn_ms,
        "synthetic_inpaint_iterations": syn_rep.iterations,
        "synthetic_inpaint_coarse_iterations": syn_rep.coarse_iterations,
        "synthetic_inpaint_rmse_m": syn_rmse,
    });
    if args.json {
        println!("{json}");
    } else {
        println!("{}", serde_json::to_string_pretty(&json).expect("json"));
    }
}
