//! Speed and accuracy of the kinematics (release build):
//!
//! ```sh
//! cargo run --release -p ur10-kinematics --example ik_bench -- --json
//! ```
//!
//! Prints `{"ik_us", "fk_us", "max_fk_err", "mean_solutions",
//! "redundant_success", "redundant_median_us", ...}`: analytic IK and FK
//! time per call over `--samples` random joint vectors (default 200 000),
//! the worst FK error of any returned IK solution, the mean number of
//! solutions, and the redundant IK success rate and median time on
//! `--targets` reachable shelf targets (default 10 000).

use std::hint::black_box;
use std::time::Instant;

use clap::Parser;
use ur10_kinematics::collision::KivaShelf;
use ur10_kinematics::redundant::{IkTarget, RedundantIkParams, solve_redundant};
use ur10_kinematics::robot::Ur10Suction;
use ur10_kinematics::sampling::{random_arm_joints, seeded_rng, shelf_targets};
use ur10_kinematics::ur::{UR10, wrap_angle};

#[derive(Parser)]
struct Args {
    /// Random joint vectors for the analytic IK/FK statistics.
    #[arg(long, default_value_t = 200_000, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    samples: usize,
    /// Shelf targets for the redundant IK.
    #[arg(long, default_value_t = 10_000, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    targets: usize,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

fn pose_err(
    a: &(nalgebra::Matrix3<f64>, nalgebra::Vector3<f64>),
    b: &(nalgebra::Matrix3<f64>, nalgebra::Vector3<f64>),
) -> f64 {
    (a.0 - b.0).abs().max().max((a.1 - b.1).abs().max())
}

use rgbd_fusion::metrics::percentile;

fn main() {
    let args = Args::parse();
    let mut rng = seeded_rng(42);
    let qs: Vec<[f64; 6]> = (0..args.samples).map(|_| random_arm_joints(&mut rng)).collect();
    let targets: Vec<_> = qs.iter().map(|q| UR10.fk_rt(q)).collect();

    let t = Instant::now();
    for q in &qs {
        black_box(UR10.fk_rt(black_box(q)));
    }
    let fk_us = t.elapsed().as_secs_f64() * 1e6 / qs.len() as f64;

    let t = Instant::now();
    let mut total = 0usize;
    for (r, p) in &targets {
        total += black_box(UR10.ik_rt(black_box(r), black_box(p), 0.0)).len();
    }
    let ik_us = t.elapsed().as_secs_f64() * 1e6 / qs.len() as f64;

    let (mut max_err, mut missing) = (0.0f64, 0usize);
    for (q, target) in qs.iter().zip(&targets) {
        let sols = UR10.ik_rt(&target.0, &target.1, q[5]);
        for s in sols.iter() {
            max_err = max_err.max(pose_err(&UR10.fk_rt(&s.q), target));
        }
        let found = sols.iter().any(|s| s.q.iter().zip(q).all(|(a, b)| wrap_angle(a - b).abs() < 1e-6));
        missing += (!found) as usize;
    }

    let robot = Ur10Suction::new();
    let shelf = KivaShelf::new(&KivaShelf::default_placement()).expect("finite placement");
    let shelf_targets = shelf_targets(&robot, &shelf, args.targets, 7);
    let params = RedundantIkParams::default();
    let home = params.q_convenient;
    let mut times = Vec::with_capacity(shelf_targets.len());
    let mut iters = Vec::new();
    let (mut ok, mut analytic) = (0usize, 0usize);
    for st in &shelf_targets {
        let t = Instant::now();
        let r = solve_redundant(&robot, &IkTarget::Pose(st.pose), &home, &params);
        times.push(t.elapsed().as_secs_f64() * 1e6);
        if let Ok(s) = r {
            ok += robot.within_limits(&s.q) as usize;
            analytic += s.analytic_start as usize;
            iters.push(s.iterations as f64);
        }
    }
    let n = shelf_targets.len().max(1) as f64;
    let median_us = percentile(&mut times, 0.5);
    let p90_us = percentile(&mut times, 0.9);
    let p99_us = percentile(&mut times, 0.99);
    let mean_iters = iters.iter().sum::<f64>() / iters.len().max(1) as f64;
    let json = serde_json::json!({
        "ik_us": ik_us,
        "fk_us": fk_us,
        "max_fk_err": max_err,
        "mean_solutions": total as f64 / qs.len() as f64,
        "inputs_not_recovered": missing,
        "samples": qs.len(),
        "redundant_targets": shelf_targets.len(),
        "redundant_success": ok as f64 / n,
        "redundant_median_us": median_us,
        "redundant_p90_us": p90_us,
        "redundant_p99_us": p99_us,
        "redundant_analytic_start": analytic as f64 / n,
        "redundant_mean_iterations": mean_iters,
    });
    if args.json {
        println!("{json}");
    } else {
        println!("{}", serde_json::to_string_pretty(&json).expect("json"));
    }
}
