//! Analytic behaviour of the TGV solver.

use tgv_upsample::{Plane, TgvParams, UpsampleError, tgv_upsample, tgv_upsample_multichannel};

fn holes(w: usize, h: usize) -> Plane {
    // Data on 30 % of the pixels, missing in blobs and lines.
    Plane::from_fn(w, h, |x, y| {
        let blob = ((x as f32 - 20.0).powi(2) + (y as f32 - 15.0).powi(2)) < 64.0;
        let band = (30..36).contains(&x);
        if blob || band || (x * 7 + y * 13) % 10 >= 3 { 0.0 } else { 1.0 }
    })
}

/// Settings that run to convergence. The released code's step update
/// (the default) shrinks the primal step so much on sparse data that the
/// second-order field needs tens of thousands of iterations to settle;
/// plain preconditioned primal–dual converges in a few thousand here.
fn converged() -> TgvParams {
    TgvParams { tolerance: 0.0, max_iterations: 10_000, step_update: false, ..Default::default() }
}

#[test]
fn constant_depth_with_holes_is_filled_exactly() {
    let (w, h) = (64, 48);
    let truth = Plane::filled(w, h, 1.25);
    let guide = Plane::from_fn(w, h, |x, y| ((x / 8 + y / 8) % 2) as f32);
    let (u, rep) = tgv_upsample(&truth, &holes(w, h), &guide, &converged()).unwrap();
    let err = u.as_slice().iter().map(|v| (v - 1.25).abs()).fold(0.0, f32::max);
    assert!(err <= 1e-3, "max error {err} after {} iterations", rep.iterations);
}

#[test]
fn planar_depth_with_holes_is_filled_exactly() {
    // Piecewise-affine functions are TGV's null space.
    let (w, h) = (64, 48);
    let truth = Plane::from_fn(w, h, |x, y| 0.8 + 0.004 * x as f32 - 0.003 * y as f32);
    let guide = Plane::from_fn(w, h, |x, _| (x as f32 / 64.0).sin());
    let (u, rep) = tgv_upsample(&truth, &holes(w, h), &guide, &converged()).unwrap();
    let err = u.as_slice().iter().zip(truth.as_slice()).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
    assert!(err <= 1e-3, "max error {err} after {} iterations", rep.iterations);
}

#[test]
fn slopes_extrapolate_past_the_data_only_when_unconstrained() {
    // A ramp known left of x = 40 only: Ferstl's unconstrained problem
    // continues it (zero energy), the default stops it at the largest
    // measured depth.
    let (w, h) = (64, 48);
    let truth = Plane::from_fn(w, h, |x, _| 0.8 + 0.004 * x as f32);
    let weight = Plane::from_fn(w, h, |x, _| if x < 40 { 1.0 } else { 0.0 });
    let guide = Plane::filled(w, h, 0.5);
    let free = TgvParams { clamp_to_data_range: false, ..converged() };
    let (u, _) = tgv_upsample(&truth, &weight, &guide, &free).unwrap();
    assert!((u.at(60, 24) - 1.04).abs() < 5e-3, "unconstrained: {}", u.at(60, 24));
    let (u, _) = tgv_upsample(&truth, &weight, &guide, &converged()).unwrap();
    let top = 0.8 + 0.004 * 39.0;
    assert!(u.as_slice().iter().all(|&v| (0.8 - 1e-5..=top + 1e-5).contains(&v)), "outside the data range");
    assert!((u.at(60, 24) - top).abs() < 1e-3, "constrained: {}", u.at(60, 24));
    assert!((u.at(20, 24) - truth.at(20, 24)).abs() < 1e-3);
}

#[test]
fn step_edge_aligned_with_guide_stays_sharp() {
    let (w, h) = (80, 40);
    let edge = 40;
    let truth = Plane::from_fn(w, h, |x, _| if x < edge { 1.0 } else { 2.0 });
    let guide = Plane::from_fn(w, h, |x, _| if x < edge { 0.1 } else { 0.9 });
    // Sparse data on every 4th pixel, never right at the edge.
    let weight = Plane::from_fn(w, h, |x, y| if x % 4 == 1 && y % 4 == 1 { 1.0 } else { 0.0 });
    let (u, _) = tgv_upsample(&truth, &weight, &guide, &converged()).unwrap();
    let row: Vec<String> = (30..50).map(|x| format!("{:.3}", u.at(x, h / 2))).collect();
    eprintln!("row: {}", row.join(" "));
    for y in 0..h {
        for x in 0..w {
            let d = (u.at(x, y) - truth.at(x, y)).abs();
            // More than 2 px from the edge the depth must be right; no blur
            // across the edge beyond 2 px.
            if x + 2 < edge || x > edge + 1 {
                assert!(d < 0.02, "({x},{y}): {} vs {}", u.at(x, y), truth.at(x, y));
            }
        }
    }
    // Right at the edge the transition is sharp (within one pixel).
    let mid = h / 2;
    assert!((u.at(edge - 1, mid) - 1.0).abs() < 0.1 && (u.at(edge, mid) - 2.0).abs() < 0.1);
}

#[test]
fn bad_input_is_a_typed_error() {
    let p = TgvParams::default();
    let d = Plane::filled(8, 8, 1.0);
    let g = Plane::filled(8, 8, 0.5);
    let zero = Plane::filled(8, 8, 0.0);
    assert!(matches!(tgv_upsample(&d, &zero, &g, &p), Err(UpsampleError::NoData)));
    let mut nan = d.clone();
    nan.as_mut_slice()[9] = f32::NAN;
    let one = Plane::filled(8, 8, 1.0);
    assert!(matches!(tgv_upsample(&nan, &one, &g, &p), Err(UpsampleError::NonFinite { what: "data", x: 1, y: 1 })));
    // NaN data where the weight is zero is ignored (no data there).
    let mut w = one.clone();
    w.as_mut_slice()[9] = 0.0;
    assert!(tgv_upsample(&nan, &w, &g, &p).is_ok());
    let small = Plane::filled(8, 7, 1.0);
    assert!(matches!(tgv_upsample(&d, &small, &g, &p), Err(UpsampleError::SizeMismatch { .. })));
    assert!(matches!(tgv_upsample(&d, &one, &small, &p), Err(UpsampleError::SizeMismatch { .. })));
    let mut neg = one.clone();
    neg.as_mut_slice()[0] = -1.0;
    assert!(matches!(tgv_upsample(&d, &neg, &g, &p), Err(UpsampleError::NegativeWeight { .. })));
    let mut gnan = g.clone();
    gnan.as_mut_slice()[3] = f32::INFINITY;
    assert!(matches!(tgv_upsample(&d, &one, &gnan, &p), Err(UpsampleError::NonFinite { what: "guide", .. })));
    let bad = TgvParams { alpha1: -1.0, ..Default::default() };
    assert!(matches!(tgv_upsample(&d, &one, &g, &bad), Err(UpsampleError::InvalidParameter(_))));
    assert!(Plane::new(3, 3, vec![0.0; 8]).is_err());
}

#[test]
fn never_emits_nan_on_hostile_input() {
    // Extreme guide contrast, tiny and huge depths, a single data pixel.
    let (w, h) = (33, 17);
    let guide = Plane::from_fn(w, h, |x, y| if (x + y) % 2 == 0 { 0.0 } else { 1e6 });
    let data = Plane::from_fn(w, h, |x, _| if x == 5 { 1e-6 } else { 1e4 });
    let mut one = Plane::filled(w, h, 0.0);
    one.as_mut_slice()[40] = 1.0;
    for weight in [one, Plane::from_fn(w, h, |x, y| ((x * y) % 3) as f32 * 1e3)] {
        let (u, _) = tgv_upsample(&data, &weight, &guide, &TgvParams::default()).unwrap();
        assert!(u.as_slice().iter().all(|v| v.is_finite()));
    }
}

#[test]
fn colour_guide_keeps_an_isoluminant_edge_that_grey_loses() {
    // Red left, green right, with equal grey value: the grey guide shows no
    // edge, the colour structure tensor does.
    let (w, h) = (80, 40);
    let edge = 40;
    let truth = Plane::from_fn(w, h, |x, _| if x < edge { 1.0 } else { 2.0 });
    let (r, g) = (0.6f32, 0.6 * 0.299 / 0.587);
    let red = Plane::from_fn(w, h, |x, _| if x < edge { r } else { 0.0 });
    let green = Plane::from_fn(w, h, |x, _| if x < edge { 0.0 } else { g });
    let blue = Plane::filled(w, h, 0.2);
    let grey = Plane::from_fn(w, h, |x, y| 0.299 * red.at(x, y) + 0.587 * green.at(x, y) + 0.114 * blue.at(x, y));
    assert!(grey.as_slice().iter().all(|v| (v - grey.at(0, 0)).abs() < 1e-6), "grey must be flat");
    let weight = Plane::from_fn(w, h, |x, y| if x % 4 == 1 && y % 4 == 1 { 1.0 } else { 0.0 });
    let p = converged();
    let (colour, _) = tgv_upsample_multichannel(&truth, &weight, &[red, green, blue], &p).unwrap();
    let (plain, _) = tgv_upsample(&truth, &weight, &grey, &p).unwrap();
    let mid = h / 2;
    // Two pixels each side of the edge (data sits at x = 37 and x = 41).
    let err = |u: &Plane| {
        let left = (38..40).map(|x| (u.at(x, mid) - 1.0).abs()).fold(0.0, f32::max);
        let right = (40..42).map(|x| (u.at(x, mid) - 2.0).abs()).fold(0.0, f32::max);
        left.max(right)
    };
    let (colour_err, plain_err) = (err(&colour), err(&plain));
    assert!(colour_err < 0.1, "colour guide blurred the edge: {colour_err}");
    assert!(plain_err > 0.2, "grey guide unexpectedly kept the edge: {plain_err}");
}

#[test]
fn one_channel_multichannel_equals_grey() {
    let (w, h) = (40, 30);
    let truth = Plane::from_fn(w, h, |x, y| 1.0 + ((x / 9 + y / 7) % 2) as f32 * 0.3);
    let guide = Plane::from_fn(w, h, |x, y| ((x / 9 + y / 7) % 2) as f32 * 0.5 + 0.01 * x as f32);
    let wt = holes(w, h);
    let p = TgvParams::default();
    let (a, ra) = tgv_upsample(&truth, &wt, &guide, &p).unwrap();
    let (b, rb) = tgv_upsample_multichannel(&truth, &wt, std::slice::from_ref(&guide), &p).unwrap();
    assert_eq!(a, b);
    assert_eq!(ra, rb);
    assert!(matches!(tgv_upsample_multichannel(&truth, &wt, &[], &p), Err(UpsampleError::InvalidParameter(_))));
}
