//! Per-target selection time on 640 × 480 masks (the issue's goal size):
//! scene-sim shelf and tote frames rendered with a 640 × 480 colour camera
//! (same field of view as the SR300 rig's 960 × 540), every target with
//! visible fraction ≥ 0.3, exact depth, default parameters, no IK filter.
//!
//! ```sh
//! RAYON_NUM_THREADS=2 cargo run --release -p grasp-select --example select_speed -- --scenes 20
//! ```

use std::time::Instant;

use clap::Parser;
use grasp_select::{Container, GraspInput, GraspParams, ObjectSettings, select_grasps};
use rgbd_fusion::CameraIntrinsics;
use scene_sim::render::{Rig, render, sample_view};
use scene_sim::scene::{Scene, SceneKind};
use scene_sim::sensor::SensorParams;

#[derive(Parser)]
struct Args {
    /// Scenes (alternating shelf and tote).
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u64).range(1..))]
    scenes: u64,
    /// Repetitions per target (median taken).
    #[arg(long, default_value_t = 3, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    repeats: usize,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Turn off the plane refit of seal-search candidates (comparison).
    #[arg(long)]
    no_refine: bool,
    /// Turn off the dense second seal-search round (comparison).
    #[arg(long)]
    no_fallback: bool,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let mut rig = Rig::dual_sr300(SensorParams::default());
    let fx = rig.units[0].color.fx() * 640.0 / rig.units[0].color.width() as f64;
    for u in &mut rig.units {
        u.color = CameraIntrinsics::new(fx, fx, 319.5, 239.5, 640, 480)?;
    }
    let mut params = GraspParams::default();
    params.search.refine_on_plane = !args.no_refine;
    if args.no_fallback {
        params.search.fallback_samples = 0;
    }
    let (mut times, mut prepare, mut found) = (Vec::new(), Vec::new(), 0usize);
    for k in 0..args.scenes {
        let kind = if k % 2 == 0 { SceneKind::Shelf } else { SceneKind::Tote };
        let scene = Scene::generate(kind, 1000 + k);
        let frame = render(&scene, &rig, &sample_view(&scene, k), k);
        let u = &frame.units[0];
        let container = Container {
            world_from_container: scene.container.world_from_container,
            size_m: scene.container.size_m,
            open_side: scene.container.open_side,
        };
        for (o, t) in scene.objects.iter().zip(&u.objects) {
            if t.visible_fraction < 0.3 {
                continue;
            }
            let mask: Vec<f32> = u.instance.iter().map(|&i| (i == o.instance_id) as u8 as f32).collect();
            let input = GraspInput {
                mask: &mask,
                depth: &u.depth_exact_color,
                intrinsics: &rig.units[0].color,
                world_from_camera: u.world_from_color,
                container: &container,
            };
            let settings = ObjectSettings::apc2016(o.class_name);
            let (mut t_obj, mut t_prep) = (Vec::new(), Vec::new());
            let mut ok = false;
            for _ in 0..args.repeats.max(1) {
                let t0 = Instant::now();
                ok = select_grasps(&input, &settings, &params).is_ok();
                t_obj.push(t0.elapsed().as_secs_f64() * 1e3);
                // Scoring no grasp: the input checks, erosion and point
                // clouds every selection starts with.
                let t0 = Instant::now();
                let _ = grasp_select::evaluate_grasps(&input, &settings, &params, &[]);
                t_prep.push(t0.elapsed().as_secs_f64() * 1e3);
            }
            t_obj.sort_by(f64::total_cmp);
            t_prep.sort_by(f64::total_cmp);
            times.push(t_obj[t_obj.len() / 2]);
            prepare.push(t_prep[t_prep.len() / 2]);
            found += ok as usize;
        }
    }
    if times.is_empty() {
        anyhow::bail!("no target at least 30 % visible in {} scenes: nothing to time", args.scenes);
    }
    let pct = |v: &[f64], q: f64| rgbd_fusion::metrics::percentile(&mut v.to_vec(), q);
    if args.json {
        println!(
            "{{\"targets\": {}, \"with_grasp\": {found}, \"median_ms\": {:.2}, \"p90_ms\": {:.2}, \"prepare_median_ms\": {:.2}}}",
            times.len(),
            pct(&times, 0.5),
            pct(&times, 0.9),
            pct(&prepare, 0.5)
        );
    } else {
        println!(
            "{} targets ({found} with a grasp): median {:.2} ms, p90 {:.2} ms per target; preparation (checks, erosion, point clouds) median {:.2} ms",
            times.len(),
            pct(&times, 0.5),
            pct(&times, 0.9),
            pct(&prepare, 0.5)
        );
    }
    Ok(())
}
