//! k-fold splits of a multi-label data set by **iterative stratification**
//! (Sechidis, Tsoumakas, Vlahavas, "On the stratification of multi-label
//! data", ECML PKDD 2011, Algorithm 1), the paper's five-fold cross
//! validation: each frame's label set is the set of objects in it.
//!
//! The algorithm: every fold `j` wants `c_j = n / k` frames and, per label
//! `l`, `c_j^l = n_l / k` frames holding `l`. While frames remain, take the
//! label with the fewest remaining frames (ties: the lower label); give
//! each of its frames to the fold that most wants that label (ties: the
//! fold that most wants frames, then a seeded random choice), and lower
//! that fold's wants for every label of the frame. Frames without labels go
//! last, to the folds that most want frames. Folds are never empty (k ≤ n
//! is required). Then, beyond the paper, single frames are moved and pairs
//! swapped between folds while that lowers the squared deviation of the
//! per-fold label counts and fold sizes from ideal: on dense label sets the
//! greedy pass alone leaves some labels 2–3 frames and some folds 7 frames
//! off.
//!
//! ```
//! use clutter_pipeline::split::iterative_stratification;
//!
//! // Six frames over two labels: each fold of three gets half of each label.
//! let labels = [vec![0], vec![0], vec![1], vec![1], vec![0, 1], vec![0, 1]];
//! let s = iterative_stratification(&labels, 2, 2, 1)?;
//! assert_eq!(s.label_counts, vec![vec![2, 2], vec![2, 2]]);
//! assert!(s.folds.iter().all(|f| f.len() == 3));
//! # Ok::<(), clutter_pipeline::split::SplitError>(())
//! ```

use rand::{RngExt, SeedableRng, rngs::StdRng};
use serde::Serialize;

/// Why a split cannot be made.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SplitError {
    /// Fewer frames than folds (a fold would be empty), or no folds.
    #[error("cannot split {frames} frames into {folds} non-empty folds")]
    TooFewFrames {
        /// Frames given.
        frames: usize,
        /// Folds asked for.
        folds: usize,
    },
    /// A frame names a label outside `0..labels`.
    #[error("frame {frame} has label {label}, but there are only {labels} labels")]
    UnknownLabel {
        /// The frame.
        frame: usize,
        /// Its label.
        label: usize,
        /// Labels declared.
        labels: usize,
    },
}

/// A k-fold split.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Split {
    /// Frame indices of each fold, ascending.
    pub folds: Vec<Vec<usize>>,
    /// Per fold, the number of its frames holding each label.
    pub label_counts: Vec<Vec<usize>>,
    /// Per frame, 0 or 1 per label.
    pub frame_labels: Vec<Vec<u8>>,
}

/// Splits frames with label sets `frame_labels` (each a list of label ids
/// in `0..labels`; duplicates are ignored) into `k` folds (module doc);
/// `seed` breaks the remaining ties.
///
/// # Errors
/// [`SplitError::TooFewFrames`] when `k == 0` or `k > frames`;
/// [`SplitError::UnknownLabel`].
pub fn iterative_stratification(
    frame_labels: &[Vec<usize>],
    labels: usize,
    k: usize,
    seed: u64,
) -> Result<Split, SplitError> {
    let n = frame_labels.len();
    if k == 0 || k > n {
        return Err(SplitError::TooFewFrames { frames: n, folds: k });
    }
    let mut sets: Vec<Vec<usize>> = Vec::with_capacity(n);
    for (frame, l) in frame_labels.iter().enumerate() {
        if let Some(&label) = l.iter().find(|&&x| x >= labels) {
            return Err(SplitError::UnknownLabel { frame, label, labels });
        }
        let mut s = l.clone();
        s.sort_unstable();
        s.dedup();
        sets.push(s);
    }
    let mut rng = StdRng::seed_from_u64(seed);
    // Desired frames per fold and per (fold, label).
    let mut want: Vec<f64> = vec![n as f64 / k as f64; k];
    let per_label: Vec<usize> = (0..labels).map(|l| sets.iter().filter(|s| s.contains(&l)).count()).collect();
    let mut want_label: Vec<Vec<f64>> = vec![per_label.iter().map(|&c| c as f64 / k as f64).collect(); k];
    let mut fold_of: Vec<Option<usize>> = vec![None; n];
    let mut remaining: Vec<usize> = per_label.clone();
    let argmax_ties = |scores: &[(f64, f64)], rng: &mut StdRng| -> usize {
        let best =
            scores.iter().copied().fold((f64::NEG_INFINITY, f64::NEG_INFINITY), |a, s| if s > a { s } else { a });
        let ties: Vec<usize> = (0..scores.len()).filter(|&j| scores[j] == best).collect();
        ties[rng.random_range(0..ties.len())]
    };
    while let Some(l) = (0..labels).filter(|&l| remaining[l] > 0).min_by_key(|&l| (remaining[l], l)) {
        for f in 0..n {
            if fold_of[f].is_some() || !sets[f].contains(&l) {
                continue;
            }
            let scores: Vec<(f64, f64)> = (0..k).map(|j| (want_label[j][l], want[j])).collect();
            let j = argmax_ties(&scores, &mut rng);
            fold_of[f] = Some(j);
            want[j] -= 1.0;
            for &m in &sets[f] {
                want_label[j][m] -= 1.0;
                remaining[m] -= 1;
            }
        }
    }
    for f in 0..n {
        if fold_of[f].is_none() {
            let scores: Vec<(f64, f64)> = (0..k).map(|j| (want[j], 0.0)).collect();
            let j = argmax_ties(&scores, &mut rng);
            fold_of[f] = Some(j);
            want[j] -= 1.0;
        }
    }
    let mut folds = vec![Vec::new(); k];
    for (f, j) in fold_of.iter().enumerate() {
        folds[j.expect("every frame placed")].push(f);
    }
    // Never an empty fold: move a frame from the largest fold (only possible
    // when label wants pulled every frame elsewhere).
    while let Some(e) = folds.iter().position(Vec::is_empty) {
        let big = (0..k).max_by_key(|&j| folds[j].len()).expect("k ≥ 1");
        let f = folds[big].pop().expect("largest fold has ≥ 2 frames as k ≤ n");
        folds[e].push(f);
    }
    let frame_matrix: Vec<Vec<u8>> = sets.iter().map(|s| (0..labels).map(|l| s.contains(&l) as u8).collect()).collect();
    refine_by_swaps(&mut folds, &frame_matrix, labels);
    for f in &mut folds {
        f.sort_unstable();
    }
    let label_counts = folds
        .iter()
        .map(|fold| (0..labels).map(|l| fold.iter().filter(|&&f| frame_matrix[f][l] == 1).count()).collect())
        .collect();
    Ok(Split { folds, label_counts, frame_labels: frame_matrix })
}

/// Sweeps of pairwise swaps at most (each sweep is `O(n² · labels)`).
const MAX_SWAP_SWEEPS: usize = 50;

/// Local refinement after the greedy pass (beyond Sechidis et al.):
/// moves of one frame and swaps of two frames between folds, taken
/// whenever they lower `Σ_fold [Σ_label (count − ideal)² + (size − n/k)²]`
/// and leave no fold empty.
fn refine_by_swaps(folds: &mut [Vec<usize>], x: &[Vec<u8>], labels: usize) {
    let k = folds.len();
    let ideal_size = x.len() as f64 / k as f64;
    let total: Vec<f64> = (0..labels).map(|l| x.iter().map(|r| r[l] as f64).sum()).collect();
    // d[j][l] = count − ideal; e[j] = size − ideal size.
    let mut d: Vec<Vec<f64>> = folds
        .iter()
        .map(|fold| {
            (0..labels).map(|l| fold.iter().map(|&f| x[f][l] as f64).sum::<f64>() - total[l] / k as f64).collect()
        })
        .collect();
    let mut e: Vec<f64> = folds.iter().map(|f| f.len() as f64 - ideal_size).collect();
    for _ in 0..MAX_SWAP_SWEEPS {
        let mut improved = false;
        for a in 0..k {
            for b in 0..k {
                if a == b {
                    continue;
                }
                // Moves a → b.
                let mut ia = 0;
                while ia < folds[a].len() {
                    let f = folds[a][ia];
                    let labels_delta: f64 =
                        (0..labels).filter(|&l| x[f][l] == 1).map(|l| 2.0 * (d[b][l] - d[a][l]) + 2.0).sum();
                    let size_delta = 2.0 * (e[b] - e[a]) + 2.0;
                    if folds[a].len() > 1 && labels_delta + size_delta < -1e-9 {
                        for l in 0..labels {
                            d[a][l] -= x[f][l] as f64;
                            d[b][l] += x[f][l] as f64;
                        }
                        e[a] -= 1.0;
                        e[b] += 1.0;
                        folds[a].swap_remove(ia);
                        folds[b].push(f);
                        improved = true;
                    } else {
                        ia += 1;
                    }
                }
                if b < a {
                    continue;
                }
                // Swaps f ∈ a with g ∈ b.
                for ia in 0..folds[a].len() {
                    for ib in 0..folds[b].len() {
                        let (f, g) = (folds[a][ia], folds[b][ib]);
                        // Fold a's count changes by s = x_g − x_f.
                        let delta: f64 = (0..labels)
                            .filter(|&l| x[f][l] != x[g][l])
                            .map(|l| {
                                let s = x[g][l] as f64 - x[f][l] as f64;
                                2.0 * s * (d[a][l] - d[b][l]) + 2.0 * s * s
                            })
                            .sum();
                        if delta < -1e-9 {
                            for l in 0..labels {
                                let s = x[g][l] as f64 - x[f][l] as f64;
                                d[a][l] += s;
                                d[b][l] -= s;
                            }
                            folds[a][ia] = g;
                            folds[b][ib] = f;
                            improved = true;
                        }
                    }
                }
            }
        }
        if !improved {
            break;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_case_follows_the_rarest_label_first() {
        // Label 2 is rarest (2 frames): they go to different folds; then label 1
        // (3 frames), then label 0 (4 frames), then the unlabelled frame.
        let labels = [vec![0], vec![0, 1], vec![0, 2], vec![1], vec![1, 2], vec![0], vec![]];
        let s = iterative_stratification(&labels, 3, 2, 7).unwrap();
        let fold_of = |f: usize| s.folds.iter().position(|fold| fold.contains(&f)).unwrap();
        assert_ne!(fold_of(2), fold_of(4), "the two frames of label 2 share a fold: {:?}", s.folds);
        // Label 1's frames: 3 over 2 folds → 2 + 1; label 0's: 4 → 2 + 2.
        let mut c1: Vec<usize> = s.label_counts.iter().map(|c| c[1]).collect();
        c1.sort();
        assert_eq!(c1, vec![1, 2]);
        assert_eq!(s.label_counts.iter().map(|c| c[0]).collect::<Vec<_>>(), vec![2, 2]);
        // 7 frames: 4 + 3.
        let mut sizes: Vec<usize> = s.folds.iter().map(Vec::len).collect();
        sizes.sort();
        assert_eq!(sizes, vec![3, 4]);
        assert_eq!(s.frame_labels[4], vec![0, 1, 1]);
    }

    #[test]
    fn one_label_everywhere_spreads_evenly_and_folds_are_never_empty() {
        let labels = vec![vec![0]; 5];
        let s = iterative_stratification(&labels, 1, 5, 1).unwrap();
        assert!(s.folds.iter().all(|f| f.len() == 1), "{:?}", s.folds);
        let none: Vec<Vec<usize>> = vec![vec![]; 11];
        let s = iterative_stratification(&none, 2, 5, 1).unwrap();
        let mut sizes: Vec<usize> = s.folds.iter().map(Vec::len).collect();
        sizes.sort();
        assert_eq!(sizes, vec![2, 2, 2, 2, 3]);
    }

    #[test]
    fn bad_requests_are_errors() {
        assert_eq!(
            iterative_stratification(&[vec![0]], 1, 2, 1),
            Err(SplitError::TooFewFrames { frames: 1, folds: 2 })
        );
        assert_eq!(
            iterative_stratification(&[vec![0], vec![3]], 2, 2, 1),
            Err(SplitError::UnknownLabel { frame: 1, label: 3, labels: 2 })
        );
        assert!(iterative_stratification(&[vec![0]], 1, 0, 1).is_err());
    }

    #[test]
    fn many_random_label_sets_stay_within_one_of_ideal() {
        let mut rng = StdRng::seed_from_u64(5);
        let labels: Vec<Vec<usize>> =
            (0..300).map(|_| (0..12).filter(|_| rng.random_range(0..4) == 0).collect()).collect();
        let s = iterative_stratification(&labels, 12, 5, 3).unwrap();
        for l in 0..12 {
            let total: usize = s.label_counts.iter().map(|c| c[l]).sum();
            let ideal = total as f64 / 5.0;
            for c in &s.label_counts {
                assert!((c[l] as f64 - ideal).abs() <= 1.0 + 1e-9, "label {l}: {:?} (ideal {ideal})", s.label_counts);
            }
        }
        for f in &s.folds {
            assert!((f.len() as f64 - 60.0).abs() <= 2.0, "{}", f.len());
        }
    }
}
