//! Evaluates suction grasp selection on scene-sim shelf and tote scenes
//! against ground truth.
//!
//! ```sh
//! cargo run --release -p grasp-select --example scene_sim_eval -- --targets 300 --seed 7 --json
//! ```
//!
//! Targets: objects with visible fraction ≥ 0.3 in the upper SR300 colour
//! camera, alternating shelf and tote scenes. A target succeeds when the
//! best candidate's contact lies ≤ 5 mm from the true target surface and
//! ≥ 90 % of the 3 cm cup disc (plane ⊥ approach at the contact) lies within
//! 4 mm of the target's true surface. "ideal" uses exact depth, "realistic"
//! the SR300 sensor depth registered into the colour camera;
//! "heuristics_only_ideal" the robot's plain heuristics (first candidate,
//! no seal score) on exact depth.
//!
//! `EVAL_DEBUG=1` prints the candidates of failed targets to stderr.

use std::time::Instant;

use clap::Parser;
use grasp_select::{Container, ContainerKind, GraspCandidate, GraspInput, GraspParams, ObjectSettings, select_grasps};
use nalgebra::{Point3, Vector3};
use rgbd_fusion::{ReprojectOptions, reproject_depth};
use scene_sim::render::{Rig, render, sample_view};
use scene_sim::scene::{OpenSide, Scene, SceneKind, SceneObject};
use scene_sim::sensor::SensorParams;

#[derive(Parser)]
struct Args {
    /// Number of targets.
    #[arg(long, default_value_t = 300)]
    targets: usize,
    /// Base seed.
    #[arg(long, default_value_t = 7)]
    seed: u64,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Override the blocking-point threshold (diagnostics).
    #[arg(long)]
    max_blocking: Option<usize>,
    /// Override the seal's support band, m (diagnostics).
    #[arg(long)]
    support_band: Option<f64>,
    /// Override the maximum plane RMS of the disc, m (diagnostics).
    #[arg(long)]
    max_plane_rms: Option<f64>,
    /// Override the number of seal-search samples (diagnostics).
    #[arg(long)]
    seal_samples: Option<usize>,
    /// Override the tilt towards the preferred axes, rad (diagnostics).
    #[arg(long)]
    max_tilt: Option<f64>,
    /// Override the sweep radius, m (diagnostics).
    #[arg(long)]
    sweep_radius: Option<f64>,
}

struct TrueSurface<'a> {
    object: &'a SceneObject,
}

impl<'a> TrueSurface<'a> {
    fn new(object: &'a SceneObject) -> Self {
        TrueSurface { object }
    }
    fn distance(&self, p: Point3<f64>) -> f64 {
        self.object.mesh.distance_to(&self.object.world_from_object, p)
    }
    /// Ground-truth success of a candidate.
    fn success(&self, c: &GraspCandidate, cup_radius: f64) -> bool {
        if self.distance(c.contact_world) > 0.005 {
            return false;
        }
        let n = c.approach_world.into_inner();
        let t = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        let u = n.cross(&t).normalize();
        let v = n.cross(&u);
        let (mut total, mut ok) = (0, 0);
        for ring in 1..=4 {
            let r = cup_radius * ring as f64 / 4.0;
            let k = 6 * ring;
            for i in 0..k {
                let a = i as f64 / k as f64 * std::f64::consts::TAU;
                let p = c.contact_world + u * (r * a.cos()) + v * (r * a.sin());
                total += 1;
                ok += (self.distance(p) <= 0.004) as usize;
            }
        }
        ok as f64 >= 0.9 * total as f64
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args = Args::parse();
    let rig = Rig::dual_sr300(SensorParams::default());
    let unit = &rig.units[0];
    let mut seal = GraspParams::default();
    if let Some(m) = args.max_blocking {
        seal.max_blocking_points = m;
    }
    if let Some(r) = args.sweep_radius {
        seal.sweep_radius_m = r;
    }
    if let Some(n) = args.seal_samples {
        seal.seal_search_samples = n;
    }
    if let Some(t) = args.max_tilt {
        seal.max_axis_tilt_rad = t;
    }
    if let Some(b) = args.support_band {
        seal.support_band_m = b;
    }
    if let Some(b) = args.max_plane_rms {
        seal.max_plane_rms_m = b;
    }
    let plain = GraspParams { use_seal_score: false, ..Default::default() };
    let (mut n, mut ok_ideal, mut ok_real, mut ok_plain) = (0usize, 0usize, 0usize, 0usize);
    let mut times = Vec::new();
    let mut failures: std::collections::BTreeMap<String, usize> = Default::default();
    let mut k = 0u64;
    while n < args.targets && k < 10 * args.targets as u64 {
        let kind = if k.is_multiple_of(2) { SceneKind::Shelf } else { SceneKind::Tote };
        let scene = Scene::generate(kind, args.seed.wrapping_mul(7919).wrapping_add(k));
        let frame = render(&scene, &rig, &sample_view(&scene, args.seed + k), args.seed ^ k);
        k += 1;
        let u = &frame.units[0];
        let registered = reproject_depth(
            &u.depth_sensor,
            &unit.depth,
            &unit.color,
            &unit.color_from_depth,
            &ReprojectOptions::default(),
        )
        .expect("sizes match");
        let container = Container {
            world_from_container: scene.container.world_from_container,
            size_m: scene.container.size_m,
            kind: if scene.container.open_side == OpenSide::Front { ContainerKind::Shelf } else { ContainerKind::Tote },
        };
        for (o, t) in scene.objects.iter().zip(&u.objects) {
            if t.visible_fraction < 0.3 || n >= args.targets {
                continue;
            }
            n += 1;
            let mask: Vec<f32> = u.instance.iter().map(|&i| (i == o.instance_id) as u8 as f32).collect();
            let settings = ObjectSettings::apc2016(o.class_name);
            let truth = TrueSurface::new(o);
            let run = |depth: &rgbd_fusion::DepthImage, params: &GraspParams| {
                let input = GraspInput {
                    mask: &mask,
                    depth,
                    intrinsics: &unit.color,
                    world_from_camera: u.world_from_color,
                    container: &container,
                };
                select_grasps(&input, &settings, params)
            };
            let t0 = Instant::now();
            let ideal = run(&u.depth_exact_color, &seal);
            times.push(t0.elapsed().as_secs_f64() * 1e3);
            match &ideal {
                Ok(c) => ok_ideal += truth.success(&c[0], seal.cup_radius_m) as usize,
                Err(e) => {
                    if std::env::var_os("EVAL_DEBUG").is_some() {
                        let p = GraspParams { use_seal_score: false, seal_search_samples: 48, ..seal.clone() };
                        let input = GraspInput {
                            mask: &mask,
                            depth: &u.depth_exact_color,
                            intrinsics: &unit.color,
                            world_from_camera: u.world_from_color,
                            container: &container,
                        };
                        if let Ok(c) = select_grasps(&input, &settings, &p) {
                            for c in c.iter().filter(|c| c.seals).take(3) {
                                let l = container.world_from_container.inverse() * c.contact_world;
                                eprintln!(
                                    "{kind:?} {e:?}: {:?} at {:.3},{:.3},{:.3} approach {:.2?} parts {:?}",
                                    c.heuristic,
                                    l.x,
                                    l.y,
                                    l.z,
                                    c.approach_world.as_ref(),
                                    c.parts
                                );
                            }
                        }
                    }
                    *failures
                        .entry(format!("ideal {}", format!("{e:?}").split([' ', '{']).next().unwrap_or("")))
                        .or_default() += 1
                }
            }
            let t0 = Instant::now();
            let real = run(&registered, &seal);
            times.push(t0.elapsed().as_secs_f64() * 1e3);
            match &real {
                Ok(c) => {
                    let good = truth.success(&c[0], seal.cup_radius_m);
                    ok_real += good as usize;
                    if !good && std::env::var_os("EVAL_DEBUG").is_some() {
                        eprintln!(
                            "real fail: contact dist {:.4} parts {:?} h {:?}",
                            truth.distance(c[0].contact_world),
                            c[0].parts,
                            c[0].heuristic
                        );
                    }
                }
                Err(e) => {
                    *failures
                        .entry(format!("realistic {}", format!("{e:?}").split([' ', '{']).next().unwrap_or("")))
                        .or_default() += 1
                }
            }
            if let Some(first) = run(&u.depth_exact_color, &plain).ok().and_then(|c| c.first().copied()) {
                ok_plain += truth.success(&first, plain.cup_radius_m) as usize;
            }
        }
    }
    let f = |ok: usize| ok as f64 / n.max(1) as f64;
    let json = serde_json::json!({
        "ideal": {"success": f(ok_ideal), "targets": n},
        "realistic": {"success": f(ok_real), "targets": n},
        "heuristics_only_ideal": {"success": f(ok_plain), "targets": n},
        "ms_per_target": median(times),
        "scenes": k,
        "ideal_failures": failures,
    });
    if args.json {
        println!("{json}");
    } else {
        println!("{}", serde_json::to_string_pretty(&json).expect("json"));
    }
}
