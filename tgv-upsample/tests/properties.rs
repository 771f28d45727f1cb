//! Property tests: guided TGV upsampling and the push–pull fill on random
//! valid inputs never panic, never return NaN, and stay within the range
//! of the known data (TGV: its default box constraint; unconstrained, its
//! second-order term overshoots next to steep random data: −1.96 m,
//! 2.16 m below the smallest depth, on a case proptest found).

use proptest::prelude::*;
use tgv_upsample::init::push_pull_fill;
use tgv_upsample::{Plane, TgvParams, tgv_upsample};

/// `(data, weight, guide)` of `w × h`: about a third of the pixels known,
/// depth 0.2–5 m, weights in (0, 1], guide in [0, 1].
fn inputs() -> impl Strategy<Value = (Plane, Plane, Plane)> {
    (4usize..32, 4usize..24).prop_flat_map(|(w, h)| {
        let n = w * h;
        (
            prop::collection::vec(0.2f32..5.0, n),
            prop::collection::vec(prop_oneof![2 => Just(0.0f32), 1 => 0.05f32..1.0], n),
            prop::collection::vec(0.0f32..1.0, n),
        )
            .prop_map(move |(d, mut wt, g)| {
                wt[0] = 1.0; // at least one known value
                let data: Vec<f32> = d.iter().zip(&wt).map(|(&d, &w)| if w > 0.0 { d } else { 0.0 }).collect();
                (
                    Plane::new(w, h, data).expect("size"),
                    Plane::new(w, h, wt).expect("size"),
                    Plane::new(w, h, g).expect("size"),
                )
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn tgv_output_is_finite_and_near_the_data_range((data, weight, guide) in inputs(), levels in 1usize..4) {
        let params = TgvParams { max_iterations: 60, min_iterations: 10, pyramid_levels: levels, coarse_iterations: 20, ..TgvParams::default() };
        let (out, report) = tgv_upsample(&data, &weight, &guide, &params).unwrap();
        prop_assert_eq!(out.size(), data.size());
        prop_assert!(report.iterations <= params.max_iterations);
        let known = data.as_slice().iter().zip(weight.as_slice()).filter(|(_, w)| **w > 0.0).map(|(d, _)| *d);
        let (lo, hi) = known.fold((f32::MAX, f32::MIN), |(lo, hi), d| (lo.min(d), hi.max(d)));
        // Only the rounding of mapping [0, 1] back to [lo, hi].
        let slack = 1e-5 * hi.abs().max(1.0);
        for &v in out.as_slice() {
            prop_assert!(v.is_finite() && v >= lo - slack && v <= hi + slack, "{v} outside [{lo}, {hi}] ± {slack}");
        }
    }

    #[test]
    fn push_pull_fills_within_the_data_range((data, weight, _) in inputs()) {
        let out = push_pull_fill(&data, &weight);
        let known = data.as_slice().iter().zip(weight.as_slice()).filter(|(_, w)| **w > 0.0).map(|(d, _)| *d);
        let (lo, hi) = known.fold((f32::MAX, f32::MIN), |(lo, hi), d| (lo.min(d), hi.max(d)));
        for &v in out.as_slice() {
            // A weighted average of known values.
            prop_assert!(v.is_finite() && v >= lo - 1e-4 && v <= hi + 1e-4, "{v} outside [{lo}, {hi}]");
        }
    }
}
