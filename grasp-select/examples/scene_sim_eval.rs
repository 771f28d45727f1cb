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
//! ≥ 90 % of the 3 cm cup disc (plane ⊥ approach at the contact, 64
//! area-uniform samples on a Vogel spiral) is supported: the true surface
//! crosses the approach line within ±4 mm of the sample.
//!
//! - "ideal": exact depth; "realistic": the SR300 sensor depth registered
//!   into the colour camera; "heuristics_only_ideal" / "_realistic": the
//!   robot's plain heuristics (first candidate, no seal score) on either.
//! - "sealable_ideal": the fraction of targets with at least one
//!   ground-truth sealing contact among up to 400 visible pixels, each
//!   approached along its true normal and not from below (an upper bound
//!   for any selector from this view, clearance ignored).
//! - `distance_criterion` repeats every figure with the looser test
//!   "sample within 4 mm of the surface in any direction", which also
//!   accepts samples hanging over an object's edge.
//!
//! `EVAL_DEBUG=1` prints the candidates of failed targets to stderr.

use std::time::Instant;

use clap::Parser;
use grasp_select::{Container, GraspCandidate, GraspError, GraspInput, GraspParams, ObjectSettings, select_grasps};
use nalgebra::{Point3, Vector3};
use rgbd_fusion::{ReprojectOptions, reproject_depth};
use scene_sim::render::{Rig, render, sample_view};
use scene_sim::scene::{Scene, SceneKind, SceneObject};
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
    /// Override the unmeasured-support cap (diagnostics).
    #[arg(long)]
    max_unmeasured: Option<f64>,
    /// Override the recentring steps (diagnostics).
    #[arg(long)]
    recentre_steps: Option<usize>,
    /// Override the interior samples (diagnostics).
    #[arg(long)]
    interior_samples: Option<usize>,
    /// Override the seal's depth tolerance, m (diagnostics).
    #[arg(long)]
    depth_tolerance: Option<f64>,
    /// Override the fallback seal-search samples (diagnostics).
    #[arg(long)]
    fallback: Option<usize>,
    /// Override the floor margin, m (diagnostics; negative keeps floor points).
    #[arg(long, allow_hyphen_values = true)]
    floor_margin: Option<f64>,
    /// Override the minimum cup-disc support (diagnostics).
    #[arg(long)]
    min_support: Option<f64>,
}

/// Ground-truth cup-disc samples: area-uniform, so the support is the
/// supported fraction of the disc's area (on four rings of 6, 12, 18 and 24
/// samples with the last on the rim, the rim ring stands for the outer
/// eighth of the radius, 23 % of the area, but carries 40 % of the samples).
const DISC_SAMPLES: usize = 64;

struct TrueSurface<'a> {
    object: &'a SceneObject,
}

impl<'a> TrueSurface<'a> {
    /// [`TrueSurface::success`] of a selected candidate.
    fn accepts(&self, c: &GraspCandidate, cup_radius: f64, strict: bool) -> bool {
        self.success(c.contact_world, &c.approach_world.into_inner(), cup_radius, strict)
    }
    fn new(object: &'a SceneObject) -> Self {
        TrueSurface { object }
    }
    fn distance(&self, p: Point3<f64>) -> f64 {
        self.object.mesh.distance_to(&self.object.world_from_object, p)
    }
    /// Ground-truth success of a grasp at `contact` along `approach`: the
    /// contact ≤ 5 mm from the true surface and ≥ 90 % of the cup disc
    /// supported. `strict`: a disc point
    /// is supported when the true surface crosses the approach line within
    /// ±4 mm of it (the cup lip touches the object there); otherwise when
    /// it is within 4 mm of the surface in any direction, which also counts
    /// disc points hanging over an object's edge.
    fn success(&self, contact: Point3<f64>, approach: &Vector3<f64>, cup_radius: f64, strict: bool) -> bool {
        if self.distance(contact) > 0.005 {
            return false;
        }
        let n = *approach;
        let t = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        let u = n.cross(&t).normalize();
        let v = n.cross(&u);
        let supported = |p: Point3<f64>| {
            if !strict {
                return self.distance(p) <= 0.004;
            }
            // Samples 1 mm apart along the approach line: one lies within
            // 0.5 mm of the crossing, so within 1 mm of the surface.
            (-4..=4).any(|k| self.distance(p + n * (k as f64 * 0.001)) <= 0.001)
        };
        let (mut total, mut ok) = (0, 0);
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        for i in 0..DISC_SAMPLES {
            let r = cup_radius * ((i as f64 + 0.5) / DISC_SAMPLES as f64).sqrt();
            let a = i as f64 * golden;
            total += 1;
            ok += supported(contact + u * (r * a.cos()) + v * (r * a.sin())) as usize;
        }
        ok as f64 >= 0.9 * total as f64
    }
}

/// Whether any visible target pixel is a ground-truth sealing contact when
/// approached along its true (exact-depth) normal, not from below: an upper
/// bound on what any selector can reach for this target from this view,
/// ignoring clearance.
fn sealable(truth: &TrueSurface<'_>, view: &GraspInput<'_>, cup_radius: f64, strict: bool) -> bool {
    let (mask, depth, cam) = (view.mask, view.depth, view.intrinsics);
    let (world_from_camera, world_from_container) = (view.world_from_camera, view.container.world_from_container);
    let (w, h) = (depth.width() as usize, depth.height() as usize);
    let pixels: Vec<usize> = (0..w * h).filter(|&i| mask[i] > 0.5 && depth.as_slice()[i] > 0.0).collect();
    let step = (pixels.len() / 400).max(1);
    let point = |x: usize, y: usize| -> Option<Point3<f64>> {
        let z = depth.get(x as u32, y as u32).filter(|z| *z > 0.0)?;
        Some(cam.back_project(nalgebra::Point2::new(x as f64, y as f64), z as f64))
    };
    pixels.iter().step_by(step).any(|&i| {
        let (x, y) = (i % w, i / w);
        if x < 2 || y < 2 || x + 2 >= w || y + 2 >= h {
            return false;
        }
        let (Some(c), Some(l), Some(r), Some(u), Some(d)) =
            (point(x, y), point(x - 2, y), point(x + 2, y), point(x, y - 2), point(x, y + 2))
        else {
            return false;
        };
        let Some(n) = (r - l).cross(&(d - u)).try_normalize(1e-12) else { return false };
        let n = if n.dot(&c.coords) > 0.0 { -n } else { n };
        let approach = world_from_camera.rotation * -n;
        // The end effector cannot push upwards from below a surface.
        if (world_from_container.rotation.inverse() * approach).z > 1e-6 {
            return false;
        }
        truth.success(world_from_camera * c, &approach, cup_radius, strict)
    })
}

/// Targets whose best candidate passes the strict and the looser
/// (distance) ground-truth test.
#[derive(Default)]
struct Tally {
    strict: usize,
    lenient: usize,
}

impl Tally {
    /// Counts `best` under both tests; returns whether it passes the strict one.
    fn count(&mut self, truth: &TrueSurface<'_>, best: &GraspCandidate, cup_radius: f64) -> bool {
        let good = truth.accepts(best, cup_radius, true);
        self.strict += good as usize;
        self.lenient += truth.accepts(best, cup_radius, false) as usize;
        good
    }
}

/// The error's variant name (`NoSeal`, `AllBlocked`, …).
fn failure_kind(e: &GraspError) -> String {
    format!("{e:?}").split([' ', '{']).next().unwrap_or("").to_owned()
}

/// The workspace's one percentile (nearest rank) at one half; NaN when empty.
fn median(mut v: Vec<f64>) -> f64 {
    rgbd_fusion::metrics::percentile(&mut v, 0.5)
}

/// The default parameters with the command line's diagnostic overrides.
fn overridden_params(args: &Args) -> GraspParams {
    let mut seal = GraspParams::default();
    if let Some(m) = args.max_blocking {
        seal.clearance.max_blocking_points = m;
    }
    if let Some(r) = args.sweep_radius {
        seal.tool.sweep_radius_m = r;
    }
    if let Some(n) = args.seal_samples {
        seal.search.seal_search_samples = n;
    }
    if let Some(t) = args.max_tilt {
        seal.search.max_axis_tilt_rad = t;
    }
    if let Some(b) = args.support_band {
        seal.seal.support_band_m = b;
    }
    if let Some(m) = args.max_unmeasured {
        seal.seal.max_unmeasured_support = m;
    }
    if let Some(r) = args.recentre_steps {
        seal.seal.recentre_steps = r;
    }
    if let Some(k) = args.interior_samples {
        seal.search.interior_samples = k;
    }
    if let Some(t) = args.depth_tolerance {
        seal.seal.depth_tolerance_m = t;
    }
    if let Some(f) = args.fallback {
        seal.search.fallback_samples = f;
    }
    if let Some(m) = args.floor_margin {
        seal.seal.floor_margin_m = m;
    }
    if let Some(m) = args.min_support {
        seal.seal.min_support = m;
    }
    if let Some(b) = args.max_plane_rms {
        seal.seal.max_plane_rms_m = b;
    }
    seal
}

/// `EVAL_DEBUG` output for a target the selector found no grasp for on
/// exact depth: the error, the object's pose, and the first three sealing
/// candidates of the plain heuristics (`heuristics`) in container coordinates.
fn print_ideal_failure(
    label: &str,
    kind: SceneKind,
    o: &SceneObject,
    visible_fraction: f32,
    e: &GraspError,
    heuristics: Result<Vec<GraspCandidate>, GraspError>,
    container: &Container,
) {
    eprintln!(
        "ideal fail {label}: {e} vis {:.2} obj_z {:.2?}",
        visible_fraction,
        (o.world_from_object.rotation * nalgebra::Vector3::z()).as_slice()
    );
    // The heuristics' candidates that seal, with their clearance.
    if let Ok(c) = heuristics {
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

fn main() {
    let args = Args::parse();
    let rig = Rig::dual_sr300(SensorParams::default());
    let unit = &rig.units[0];
    let seal = overridden_params(&args);
    // Refused up front: a bad value would otherwise fail every grasp and be
    // counted as a failed target.
    if let Err(e) = seal.validate() {
        eprintln!("scene_sim_eval: {e}");
        std::process::exit(2);
    }
    let plain = GraspParams { use_seal_score: false, ..Default::default() };
    let mut n = 0usize;
    let (mut n_sealable, mut n_sealable_lenient) = (0usize, 0usize);
    let (mut ideal_ok, mut real_ok, mut plain_ok, mut plain_real_ok) =
        (Tally::default(), Tally::default(), Tally::default(), Tally::default());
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
            open_side: scene.container.open_side,
        };
        for (o, t) in scene.objects.iter().zip(&u.objects) {
            if t.visible_fraction < 0.3 || n >= args.targets {
                continue;
            }
            n += 1;
            let mask: Vec<f32> = u.instance.iter().map(|&i| (i == o.instance_id) as u8 as f32).collect();
            let settings = ObjectSettings::apc2016(o.class_name);
            let truth = TrueSurface::new(o);
            let exact_view = GraspInput {
                mask: &mask,
                depth: &u.depth_exact_color,
                intrinsics: &unit.color,
                world_from_camera: u.world_from_color,
                container: &container,
            };
            let run = |depth: &rgbd_fusion::DepthImage, params: &GraspParams| {
                select_grasps(&GraspInput { depth, ..exact_view }, &settings, params)
            };
            let can_seal = |strict| sealable(&truth, &exact_view, seal.tool.cup_radius_m, strict);
            let feasible = can_seal(true);
            n_sealable += feasible as usize;
            n_sealable_lenient += can_seal(false) as usize;
            let t0 = Instant::now();
            let ideal = run(&u.depth_exact_color, &seal);
            times.push(t0.elapsed().as_secs_f64() * 1e3);
            match &ideal {
                Ok(c) => {
                    let good = ideal_ok.count(&truth, &c[0], seal.tool.cup_radius_m);
                    if !good && std::env::var_os("EVAL_DEBUG").is_some() {
                        eprintln!(
                            "ideal wrong #{n} {kind:?} {} (sealable {feasible}): contact dist {:.4} parts {:?} h {:?} approach {:.2?}",
                            o.class_name,
                            truth.distance(c[0].contact_world),
                            c[0].parts,
                            c[0].heuristic,
                            c[0].approach_world.as_ref()
                        );
                    }
                }
                Err(e) => {
                    if std::env::var_os("EVAL_DEBUG").is_some() {
                        let p = GraspParams { use_seal_score: false, ..seal.clone() };
                        let label = format!("#{n} {kind:?} {} (sealable {feasible})", o.class_name);
                        print_ideal_failure(
                            &label,
                            kind,
                            o,
                            t.visible_fraction,
                            e,
                            run(&u.depth_exact_color, &p),
                            &container,
                        );
                    }
                    *failures.entry(format!("ideal {}", failure_kind(e))).or_default() += 1
                }
            }
            let t0 = Instant::now();
            let real = run(&registered, &seal);
            times.push(t0.elapsed().as_secs_f64() * 1e3);
            match &real {
                Ok(c) => {
                    let good = real_ok.count(&truth, &c[0], seal.tool.cup_radius_m);
                    if !good && std::env::var_os("EVAL_DEBUG").is_some() {
                        eprintln!(
                            "real wrong #{n} {kind:?} {}: contact dist {:.4} parts {:?} h {:?}",
                            o.class_name,
                            truth.distance(c[0].contact_world),
                            c[0].parts,
                            c[0].heuristic
                        );
                    }
                }
                Err(e) => *failures.entry(format!("realistic {}", failure_kind(e))).or_default() += 1,
            }
            for (depth, tally) in [(&u.depth_exact_color, &mut plain_ok), (&registered, &mut plain_real_ok)] {
                if let Some(first) = run(depth, &plain).ok().and_then(|c| c.first().copied()) {
                    tally.count(&truth, &first, plain.tool.cup_radius_m);
                }
            }
        }
    }
    let f = |ok: usize| ok as f64 / n.max(1) as f64;
    let json = serde_json::json!({
        "ideal": {"success": f(ideal_ok.strict), "targets": n},
        "realistic": {"success": f(real_ok.strict), "targets": n},
        "heuristics_only_ideal": {"success": f(plain_ok.strict), "targets": n},
        "heuristics_only_realistic": {"success": f(plain_real_ok.strict), "targets": n},
        "sealable_ideal": f(n_sealable),
        "distance_criterion": {
            "ideal": f(ideal_ok.lenient),
            "realistic": f(real_ok.lenient),
            "heuristics_only_ideal": f(plain_ok.lenient),
            "heuristics_only_realistic": f(plain_real_ok.lenient),
            "sealable_ideal": f(n_sealable_lenient),
        },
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
