//! Criterion benchmarks: TGV primal–dual iterations at 640 × 480 (ten
//! iterations per sample, no pyramid: divide by ten for one iteration) and
//! the push–pull start value.
//!
//! `cargo bench -p tgv-upsample`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use tgv_upsample::init::push_pull_fill;
use tgv_upsample::{Plane, TgvParams, tgv_upsample};

/// A box on a slanted floor, depth known on a sparse grid (as ×4
/// upsampling), with a matching grey guide.
fn scene(w: usize, h: usize) -> (Plane, Plane, Plane) {
    let depth = |x: usize, y: usize| {
        if (250..400).contains(&x) && (180..330).contains(&y) { 0.62 } else { 0.7 + 0.0004 * y as f32 }
    };
    let known = |x: usize, y: usize| x.is_multiple_of(4) && y.is_multiple_of(4);
    let data = Plane::from_fn(w, h, |x, y| if known(x, y) { depth(x, y) } else { 0.0 });
    let weight = Plane::from_fn(w, h, |x, y| known(x, y) as u8 as f32);
    let guide = Plane::from_fn(w, h, |x, y| (depth(x, y) - 0.5) * 2.0 + 0.05 * (((x / 7) + (y / 5)) % 2) as f32);
    (data, weight, guide)
}

fn benches(c: &mut Criterion) {
    let (data, weight, guide) = scene(640, 480);
    let params = TgvParams {
        max_iterations: 10,
        min_iterations: 10,
        tolerance: 0.0,
        pyramid_levels: 1,
        coarse_iterations: 0,
        ..TgvParams::default()
    };
    let mut g = c.benchmark_group("tgv");
    g.sample_size(20);
    g.bench_function("tgv_10_iterations_640x480", |b| {
        b.iter(|| black_box(tgv_upsample(black_box(&data), &weight, &guide, &params).expect("valid input")))
    });
    g.bench_function("push_pull_fill_640x480", |b| b.iter(|| black_box(push_pull_fill(black_box(&data), &weight))));
    g.finish();
}

criterion_group!(tgv, benches);
criterion_main!(tgv);
