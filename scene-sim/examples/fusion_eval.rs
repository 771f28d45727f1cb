//! Fusion and proposal accuracy on scene-sim frames (ground truth known).
//!
//! ```sh
//! cargo run --release -p scene-sim --example fusion_eval -- --frames 20 --seed 1 --json
//! ```
//!
//! Fusion: dual-SR300 shelf frames with the realistic sensor model, fused
//! into the upper colour camera; for each single unit (reprojected) and both
//! rules, the mean absolute error against the exact depth and the coverage
//! of the pixels that have exact depth; `beats_*` compare errors on the
//! pixels both have. Proposals: recall of objects with visible fraction
//! ≥ 0.3 at IoU ≥ 0.5, on the ideal sensor preset.

use clap::Parser;
use rgbd_fusion::fusion::{DepthSource, FusionRule, fuse_depth};
use rgbd_fusion::metrics::DepthErrorAccumulator;
use rgbd_fusion::proposals::{ProposalParams, box_iou, rgbd_proposals};
use rgbd_fusion::{DepthImage, ReprojectOptions, reproject_depth};
use scene_sim::render::{Rig, fusion_sources, render, sample_view};
use scene_sim::scene::{Scene, SceneKind};
use scene_sim::sensor::SensorParams;

#[derive(Parser)]
struct Args {
    /// Frames to evaluate.
    #[arg(long, default_value_t = 20)]
    frames: u64,
    /// Base seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    let rig = Rig::dual_sr300(SensorParams::default());
    let ideal = Rig::dual_sr300(SensorParams::ideal());
    let names = ["upper", "lower", "paper", "released", "paper_artifact_aware", "released_artifact_aware"];
    let mut acc: Vec<DepthErrorAccumulator> = (0..6).map(|_| DepthErrorAccumulator::default()).collect();
    // Pairwise: fused vs each unit on pixels both have.
    let mut pair = [(0.0f64, 0.0f64, 0usize); 8];
    let (mut found, mut total) = (0usize, 0usize);
    let band = rig.wall_artifact_weights(0, 0.05);
    for k in 0..a.frames {
        let scene = Scene::generate(SceneKind::Shelf, a.seed * 1000 + k);
        let view = sample_view(&scene, a.seed + k);
        let frame = render(&scene, &rig, &view, k);
        let up = &frame.units[0];
        let reference = rig.units[0].color;
        let plain = fusion_sources(&rig, &frame, &[]);
        let (upper, lower) = (plain[0], plain[1]);
        let opts = ReprojectOptions::default();
        let single =
            |s: &DepthSource| reproject_depth(s.depth, s.intrinsics, &reference, &s.reference_from_source, &opts);
        // Sensor-aware variant: trust each unit less where it has its wall artefact.
        let aware = fusion_sources(&rig, &frame, &[Some(&band), Some(&band)]);
        let (upper_w, lower_w) = (aware[0], aware[1]);
        let outs: Vec<DepthImage> = vec![
            single(&upper)?,
            single(&lower)?,
            fuse_depth(&[upper, lower], &reference, &FusionRule::paper())?.depth,
            fuse_depth(&[upper, lower], &reference, &FusionRule::released())?.depth,
            fuse_depth(&[upper_w, lower_w], &reference, &FusionRule::paper())?.depth,
            fuse_depth(&[upper_w, lower_w], &reference, &FusionRule::released())?.depth,
        ];
        let gt = &up.depth_exact_color;
        for (m, o) in outs.iter().enumerate() {
            acc[m].add(o, gt)?;
        }
        for (fused, slot) in [(2usize, 0usize), (2, 1), (3, 2), (3, 3), (4, 4), (4, 5), (5, 6), (5, 7)] {
            let unit = slot % 2;
            for i in 0..gt.as_slice().len() {
                let (g, f, u) = (gt.as_slice()[i], outs[fused].as_slice()[i], outs[unit].as_slice()[i]);
                if g > 0.0 && f > 0.0 && u > 0.0 {
                    pair[slot].0 += (f - g).abs() as f64;
                    pair[slot].1 += (u - g).abs() as f64;
                    pair[slot].2 += 1;
                }
            }
        }
        // Proposals on the ideal sensor.
        let fi = render(&scene, &ideal, &view, k);
        let u = &fi.units[0];
        let props = rgbd_proposals(&u.color, &u.depth_exact_color, &ideal.units[0].color, &ProposalParams::default())?;
        for t in u.objects.iter().filter(|t| t.visible_fraction >= 0.3) {
            let Some(b) = t.visible_box else { continue };
            total += 1;
            found += props.iter().any(|p| box_iou(p.bbox, b) >= 0.5) as usize;
        }
    }
    let stats: Vec<_> = acc.into_iter().map(|a| a.finish()).collect();
    let mut table = serde_json::Map::new();
    for (n, s) in names.iter().zip(&stats) {
        table.insert(n.to_string(), serde_json::json!({"mean_abs_err_m": s.mean_abs_m, "median_abs_err_m": s.median_abs_m, "coverage": s.coverage}));
    }
    let cmp = |s: (f64, f64, usize)| serde_json::json!({"fused_mean_abs_m": s.0 / s.2.max(1) as f64, "unit_mean_abs_m": s.1 / s.2.max(1) as f64, "pixels": s.2});
    let json = serde_json::json!({
        "frames": a.frames, "fusion": table,
        "paper_vs_upper": cmp(pair[0]), "paper_vs_lower": cmp(pair[1]),
        "released_vs_upper": cmp(pair[2]), "released_vs_lower": cmp(pair[3]),
        "paper_aware_vs_upper": cmp(pair[4]), "paper_aware_vs_lower": cmp(pair[5]),
        "released_aware_vs_upper": cmp(pair[6]), "released_aware_vs_lower": cmp(pair[7]),
        "proposal_recall_iou50": found as f64 / total.max(1) as f64, "proposal_targets": total,
    });
    if a.json {
        println!("{json}")
    } else {
        println!("{}", serde_json::to_string_pretty(&json)?)
    }
    Ok(())
}
