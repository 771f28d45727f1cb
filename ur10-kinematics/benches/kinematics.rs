//! Criterion benchmarks: closed-form FK and IK of the UR10, FK of the full
//! 8-joint robot, and the redundant IK on shelf targets.
//!
//! `cargo bench -p ur10-kinematics`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use ur10_kinematics::collision::KivaShelf;
use ur10_kinematics::redundant::{IkTarget, RedundantIkParams, solve_redundant};
use ur10_kinematics::robot::Ur10Suction;
use ur10_kinematics::sampling::{random_arm_joints, seeded_rng, shelf_targets};
use ur10_kinematics::ur::UR10;

fn benches(c: &mut Criterion) {
    let mut rng = seeded_rng(1);
    let qs: Vec<[f64; 6]> = (0..1024).map(|_| random_arm_joints(&mut rng)).collect();
    let poses: Vec<_> = qs.iter().map(|q| UR10.fk_rt(q)).collect();
    let mut i = 0;
    c.bench_function("ur10_fk", |b| {
        b.iter(|| {
            i = (i + 1) & 1023;
            black_box(UR10.fk_rt(black_box(&qs[i])))
        })
    });
    c.bench_function("ur10_analytic_ik", |b| {
        b.iter(|| {
            i = (i + 1) & 1023;
            let (r, p) = &poses[i];
            black_box(UR10.ik_rt(black_box(r), black_box(p), 0.0))
        })
    });
    let robot = Ur10Suction::new();
    let q8 = [0.1, -1.2, 1.5, -0.3, 1.2, 0.4, 0.1, 0.3];
    c.bench_function("robot_fk_8_joints", |b| b.iter(|| black_box(robot.fk(black_box(&q8)))));
    let shelf = KivaShelf::new(&KivaShelf::default_placement()).expect("finite");
    let targets = shelf_targets(&robot, &shelf, 256, 3);
    let params = RedundantIkParams::default();
    c.bench_function("redundant_ik_shelf", |b| {
        b.iter(|| {
            i = (i + 1) & 255;
            black_box(solve_redundant(&robot, &IkTarget::Pose(targets[i].pose), &params.q_convenient, &params).ok())
        })
    });
}

criterion_group!(kinematics, benches);
criterion_main!(kinematics);
