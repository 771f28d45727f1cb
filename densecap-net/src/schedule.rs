//! The paper's learning-rate schedule (Adam): the base rate for 15 epochs,
//! linear to a tenth of it over the next 85, then constant; half of that
//! (5e-7 for the paper's 1e-5 base) from epoch 200 and a hundredth (1e-7)
//! from 250. `epoch_scale` stretches or compresses every boundary, for
//! runs shorter than the paper's 300 epochs.

use serde::{Deserialize, Serialize};

/// Epoch boundaries of the paper's schedule.
const HOLD_EPOCHS: f64 = 15.0;
const DECAY_END: f64 = 100.0;
const STEP1: f64 = 200.0;
const STEP2: f64 = 250.0;

/// The schedule's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LrSchedule {
    /// The rate of the first 15 epochs (paper: 1e-5).
    pub base: f64,
    /// Multiplies every epoch boundary (1 = the paper's; 0.1: the decay ends at epoch 10).
    pub epoch_scale: f64,
}

impl LrSchedule {
    /// The paper's schedule: 1e-5, boundaries as published.
    pub fn paper() -> Self {
        Self { base: 1e-5, epoch_scale: 1.0 }
    }

    /// The rate at (fractional) epoch `epoch`.
    pub fn lr(&self, epoch: f64) -> f64 {
        let e = epoch / self.epoch_scale.max(f64::MIN_POSITIVE);
        let factor = if e < HOLD_EPOCHS {
            1.0
        } else if e < DECAY_END {
            1.0 - 0.9 * (e - HOLD_EPOCHS) / (DECAY_END - HOLD_EPOCHS)
        } else if e < STEP1 {
            0.1
        } else if e < STEP2 {
            0.05
        } else {
            0.01
        };
        self.base * factor
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_values() {
        let s = LrSchedule::paper();
        assert_eq!(s.lr(0.0), 1e-5);
        assert_eq!(s.lr(14.9), 1e-5);
        assert!((s.lr(57.5) - 5.5e-6).abs() < 1e-12);
        assert!((s.lr(100.0) - 1e-6).abs() < 1e-15);
        assert!((s.lr(199.0) - 1e-6).abs() < 1e-15);
        assert!((s.lr(200.0) - 5e-7).abs() < 1e-15);
        assert!((s.lr(260.0) - 1e-7).abs() < 1e-15);
        let short = LrSchedule { base: 1e-4, epoch_scale: 0.1 };
        assert_eq!(short.lr(1.4), 1e-4);
        assert!((short.lr(10.0) - 1e-5).abs() < 1e-12);
    }
}
