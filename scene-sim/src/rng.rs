//! The generator behind every random choice of a scene: `rand`'s
//! [`Xoshiro256PlusPlus`], named after its algorithm so a seed gives the same
//! scenes on every platform (for a given `rand` minor version; the lock file
//! pins it). The helpers below are the sampling rules scene-sim uses.

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;

/// Seeded generator with the ranges scene-sim samples from.
#[derive(Debug, Clone)]
pub struct Rng(Xoshiro256PlusPlus);

impl Rng {
    /// From a seed.
    pub fn new(seed: u64) -> Self {
        Rng(Xoshiro256PlusPlus::seed_from_u64(seed))
    }
    /// 64 random bits (seeds for derived generators).
    pub fn next_u64(&mut self) -> u64 {
        rand::Rng::next_u64(&mut self.0)
    }
    /// Uniform in `[lo, hi)`; `lo` when the range is empty.
    pub fn f64(&mut self, lo: f64, hi: f64) -> f64 {
        if hi > lo { self.0.random_range(lo..hi) } else { lo }
    }
    /// Uniform in `[lo, hi)`, f32; `lo` when the range is empty.
    pub fn f32(&mut self, lo: f32, hi: f32) -> f32 {
        if hi > lo { self.0.random_range(lo..hi) } else { lo }
    }
    /// Uniform integer in `[lo, hi]`; `lo` when `hi < lo`.
    pub fn int(&mut self, lo: usize, hi: usize) -> usize {
        if hi > lo { self.0.random_range(lo..=hi) } else { lo }
    }
    /// Standard normal.
    pub fn normal(&mut self) -> f64 {
        self.0.sample(StandardNormal)
    }
}

#[cfg(test)]
mod tests {
    use super::Rng;

    #[test]
    fn same_seed_same_stream_and_ranges_hold() {
        let (mut a, mut b) = (Rng::new(7), Rng::new(7));
        for _ in 0..1000 {
            let x = a.f64(-2.0, 3.0);
            assert_eq!(x, b.f64(-2.0, 3.0));
            assert!((-2.0..3.0).contains(&x));
            let k = a.int(3, 5);
            assert_eq!(k, b.int(3, 5));
            assert!((3..=5).contains(&k));
        }
        assert_ne!(Rng::new(7).f64(0.0, 1.0), Rng::new(8).f64(0.0, 1.0));
        assert_eq!(Rng::new(1).f64(2.0, 2.0), 2.0);
        let n = 20_000;
        let mut g = Rng::new(3);
        let xs: Vec<f64> = (0..n).map(|_| g.normal()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.03 && (var - 1.0).abs() < 0.05, "mean {mean} var {var}");
    }
}
