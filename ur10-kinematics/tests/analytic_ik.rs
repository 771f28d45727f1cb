//! The ur_kinematics test set: all 5⁶ joint vectors over
//! {−π, −π/2, 0, π/2, π} plus 10 000 random ones, FK → IK → FK.

use ur10_kinematics::sampling::{random_arm_joints, seeded_rng};
use ur10_kinematics::ur::{UR10, wrap_angle};

fn err(
    a: &(nalgebra::Matrix3<f64>, nalgebra::Vector3<f64>),
    b: &(nalgebra::Matrix3<f64>, nalgebra::Vector3<f64>),
) -> f64 {
    (a.0 - b.0).abs().max().max((a.1 - b.1).abs().max())
}

fn check(q: &[f64; 6], must_contain_input: bool) -> usize {
    let target = UR10.fk_rt(q);
    let sols = UR10.ik_rt(&target.0, &target.1, q[5]);
    assert!(!sols.is_empty(), "no solution for {q:?}");
    for s in sols.iter() {
        let e = err(&UR10.fk_rt(&s.q), &target);
        assert!(e <= 1e-9, "FK error {e:e} for solution {:?} of {q:?}", s.q);
        assert!(s.q.iter().all(|v| *v > -std::f64::consts::PI - 1e-12 && *v <= std::f64::consts::PI + 1e-12));
    }
    if must_contain_input {
        let found = sols.iter().any(|s| s.q.iter().zip(q).all(|(a, b)| wrap_angle(a - b).abs() < 1e-7));
        assert!(found, "input {q:?} not among {:?}", sols.as_slice());
    }
    sols.len()
}

#[test]
fn grid_of_5_pow_6_round_trips() {
    use std::f64::consts::{FRAC_PI_2, PI};
    let vals = [-PI, -FRAC_PI_2, 0.0, FRAC_PI_2, PI];
    let mut n = 0;
    for i in 0..5usize.pow(6) {
        let mut k = i;
        let q: [f64; 6] = std::array::from_fn(|_| {
            let v = vals[k % 5];
            k /= 5;
            v
        });
        // The grid is full of singular configurations (q3 or q5 in {0, ±π}).
        // The q6 hint makes even wrist-singular inputs recoverable.
        check(&q, true);
        n += 1;
    }
    assert_eq!(n, 15_625);
}

#[test]
fn random_joint_vectors_round_trip() {
    let mut rng = seeded_rng(3);
    let mut total = 0;
    for _ in 0..10_000 {
        total += check(&random_arm_joints(&mut rng), true);
    }
    let mean = total as f64 / 10_000.0;
    // ur_kinematics finds 7.21 on average on random joint vectors.
    assert!((mean - 7.21).abs() < 0.1, "mean solutions {mean}");
}
