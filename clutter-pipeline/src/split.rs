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
    /// Fewer groups than folds (a fold would be empty), or no folds.
    #[error("cannot split {groups} scene(s) into {folds} non-empty folds (each scene's frames stay in one fold)")]
    TooFewGroups {
        /// Groups given.
        groups: usize,
        /// Folds asked for.
        folds: usize,
    },
    /// Not one group id per frame.
    #[error("{groups} group ids for {frames} frames")]
    GroupMismatch {
        /// Frames given.
        frames: usize,
        /// Group ids given.
        groups: usize,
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
    let frame_matrix = label_matrix(frame_labels, labels)?;
    let counts: Vec<Vec<f64>> = frame_matrix.iter().map(|r| r.iter().map(|&v| f64::from(v)).collect()).collect();
    let folds = stratify(&counts, &vec![1.0; n], k, seed);
    Ok(split_of(folds, frame_matrix))
}

/// Like [`iterative_stratification`], but every group of frames (`groups`:
/// a group id per frame, e.g. the views of one scene or the frames of one
/// recording folder) stays within one fold, so no test frame shares its
/// scene with a training frame. The groups are the units of the algorithm:
/// a group wants as many places in a fold as it has frames, and counts once
/// per frame for each label its frames hold.
///
/// # Errors
/// [`SplitError::GroupMismatch`] when `groups` is not one id per frame;
/// [`SplitError::TooFewGroups`] when `k == 0` or `k >` the number of
/// groups; [`SplitError::UnknownLabel`].
pub fn grouped_iterative_stratification(
    frame_labels: &[Vec<usize>],
    groups: &[usize],
    labels: usize,
    k: usize,
    seed: u64,
) -> Result<Split, SplitError> {
    if groups.len() != frame_labels.len() {
        return Err(SplitError::GroupMismatch { frames: frame_labels.len(), groups: groups.len() });
    }
    let frame_matrix = label_matrix(frame_labels, labels)?;
    // Groups in order of first appearance.
    let mut ids: Vec<usize> = Vec::new();
    let mut members: Vec<Vec<usize>> = Vec::new();
    for (f, &g) in groups.iter().enumerate() {
        match ids.iter().position(|&id| id == g) {
            Some(i) => members[i].push(f),
            None => {
                ids.push(g);
                members.push(vec![f]);
            }
        }
    }
    if k == 0 || k > members.len() {
        return Err(SplitError::TooFewGroups { groups: members.len(), folds: k });
    }
    let counts: Vec<Vec<f64>> = members
        .iter()
        .map(|m| (0..labels).map(|l| m.iter().map(|&f| f64::from(frame_matrix[f][l])).sum()).collect())
        .collect();
    let sizes: Vec<f64> = members.iter().map(|m| m.len() as f64).collect();
    let folds = stratify(&counts, &sizes, k, seed)
        .into_iter()
        .map(|fold| fold.iter().flat_map(|&g| members[g].iter().copied()).collect())
        .collect();
    Ok(split_of(folds, frame_matrix))
}

/// 0/1 per label per frame; rejects labels outside `0..labels`.
fn label_matrix(frame_labels: &[Vec<usize>], labels: usize) -> Result<Vec<Vec<u8>>, SplitError> {
    frame_labels
        .iter()
        .enumerate()
        .map(|(frame, l)| match l.iter().find(|&&x| x >= labels) {
            Some(&label) => Err(SplitError::UnknownLabel { frame, label, labels }),
            None => Ok((0..labels).map(|v| u8::from(l.contains(&v))).collect()),
        })
        .collect()
}

/// The [`Split`] of frame folds `folds` (sorted here).
fn split_of(mut folds: Vec<Vec<usize>>, frame_matrix: Vec<Vec<u8>>) -> Split {
    for f in &mut folds {
        f.sort_unstable();
    }
    let labels = frame_matrix.first().map_or(0, Vec::len);
    let label_counts = folds
        .iter()
        .map(|fold| (0..labels).map(|l| fold.iter().filter(|&&f| frame_matrix[f][l] == 1).count()).collect())
        .collect();
    Split { folds, label_counts, frame_labels: frame_matrix }
}

/// Iterative stratification of examples with per-label frame counts `x`
/// and sizes `w` (frames) into `k ≤ x.len()` non-empty folds of example
/// indices: the greedy pass of Sechidis et al., then [`refine_by_swaps`].
fn stratify(x: &[Vec<f64>], w: &[f64], k: usize, seed: u64) -> Vec<Vec<usize>> {
    let n = x.len();
    let labels = x.first().map_or(0, Vec::len);
    let mut rng = StdRng::seed_from_u64(seed);
    // Desired frames per fold and per (fold, label).
    let mut want: Vec<f64> = vec![w.iter().sum::<f64>() / k as f64; k];
    let per_label: Vec<f64> = (0..labels).map(|l| x.iter().map(|r| r[l]).sum()).collect();
    let mut want_label: Vec<Vec<f64>> = vec![per_label.iter().map(|&c| c / k as f64).collect(); k];
    let mut fold_of: Vec<Option<usize>> = vec![None; n];
    let mut remaining: Vec<f64> = per_label;
    let argmax_ties = |scores: &[(f64, f64)], rng: &mut StdRng| -> usize {
        let best =
            scores.iter().copied().fold((f64::NEG_INFINITY, f64::NEG_INFINITY), |a, s| if s > a { s } else { a });
        let ties: Vec<usize> = (0..scores.len()).filter(|&j| scores[j] == best).collect();
        ties[rng.random_range(0..ties.len())]
    };
    // The label with the fewest frames left (ties: the lower label).
    let rarest = |remaining: &[f64]| {
        (0..labels)
            .filter(|&l| remaining[l] > 0.0)
            .min_by(|&a, &b| remaining[a].total_cmp(&remaining[b]).then(a.cmp(&b)))
    };
    while let Some(l) = rarest(&remaining) {
        for f in 0..n {
            if fold_of[f].is_some() || x[f][l] == 0.0 {
                continue;
            }
            let scores: Vec<(f64, f64)> = (0..k).map(|j| (want_label[j][l], want[j])).collect();
            let j = argmax_ties(&scores, &mut rng);
            fold_of[f] = Some(j);
            want[j] -= w[f];
            for m in 0..labels {
                want_label[j][m] -= x[f][m];
                remaining[m] -= x[f][m];
            }
        }
    }
    for f in 0..n {
        if fold_of[f].is_none() {
            let scores: Vec<(f64, f64)> = (0..k).map(|j| (want[j], 0.0)).collect();
            let j = argmax_ties(&scores, &mut rng);
            fold_of[f] = Some(j);
            want[j] -= w[f];
        }
    }
    let mut folds = vec![Vec::new(); k];
    for (f, j) in fold_of.iter().enumerate() {
        folds[j.expect("every example placed")].push(f);
    }
    // Never an empty fold: move an example from the fold with most
    // (only possible when label wants pulled every example elsewhere).
    while let Some(e) = folds.iter().position(Vec::is_empty) {
        let big = (0..k).max_by_key(|&j| folds[j].len()).expect("k ≥ 1");
        let f = folds[big].pop().expect("largest fold has ≥ 2 examples as k ≤ n");
        folds[e].push(f);
    }
    refine_by_swaps(&mut folds, x, w);
    folds
}

/// Sweeps of pairwise swaps at most (each sweep is `O(n² · labels)`).
const MAX_SWAP_SWEEPS: usize = 50;

/// Local refinement after the greedy pass (beyond Sechidis et al.):
/// moves of one example and swaps of two examples between folds, taken
/// whenever they lower `Σ_fold [Σ_label (count − ideal)² + (size − ideal)²]`
/// (counts and sizes in frames) and leave no fold empty.
fn refine_by_swaps(folds: &mut [Vec<usize>], x: &[Vec<f64>], w: &[f64]) {
    let k = folds.len();
    let labels = x.first().map_or(0, Vec::len);
    let ideal_size = w.iter().sum::<f64>() / k as f64;
    let total: Vec<f64> = (0..labels).map(|l| x.iter().map(|r| r[l]).sum()).collect();
    // d[j][l] = count − ideal; e[j] = size − ideal size.
    let mut d: Vec<Vec<f64>> = folds
        .iter()
        .map(|fold| (0..labels).map(|l| fold.iter().map(|&f| x[f][l]).sum::<f64>() - total[l] / k as f64).collect())
        .collect();
    let mut e: Vec<f64> = folds.iter().map(|f| f.iter().map(|&g| w[g]).sum::<f64>() - ideal_size).collect();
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
                    let labels_delta: f64 = (0..labels)
                        .filter(|&l| x[f][l] != 0.0)
                        .map(|l| 2.0 * x[f][l] * (d[b][l] - d[a][l]) + 2.0 * x[f][l] * x[f][l])
                        .sum();
                    let size_delta = 2.0 * w[f] * (e[b] - e[a]) + 2.0 * w[f] * w[f];
                    if folds[a].len() > 1 && labels_delta + size_delta < -1e-9 {
                        for l in 0..labels {
                            d[a][l] -= x[f][l];
                            d[b][l] += x[f][l];
                        }
                        e[a] -= w[f];
                        e[b] += w[f];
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
                // Swaps f ∈ a with g ∈ b: fold a's counts change by s = x_g − x_f.
                for ia in 0..folds[a].len() {
                    for ib in 0..folds[b].len() {
                        let (f, g) = (folds[a][ia], folds[b][ib]);
                        let change = |u: f64, v: f64, da: f64, db: f64| {
                            let s = v - u;
                            2.0 * s * (da - db) + 2.0 * s * s
                        };
                        let delta: f64 = (0..labels)
                            .filter(|&l| x[f][l] != x[g][l])
                            .map(|l| change(x[f][l], x[g][l], d[a][l], d[b][l]))
                            .sum::<f64>()
                            + change(w[f], w[g], e[a], e[b]);
                        if delta < -1e-9 {
                            for l in 0..labels {
                                let s = x[g][l] - x[f][l];
                                d[a][l] += s;
                                d[b][l] -= s;
                            }
                            let s = w[g] - w[f];
                            e[a] += s;
                            e[b] -= s;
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
    fn groups_stay_whole_and_are_stratified_by_their_frames() {
        // Four scenes of two views; scene ids arbitrary and views interleaved.
        let labels = [vec![0], vec![1], vec![0], vec![1], vec![0, 2], vec![1], vec![0, 2], vec![1]];
        let groups = [7, 3, 7, 3, 9, 1, 9, 1];
        let s = grouped_iterative_stratification(&labels, &groups, 3, 2, 4).unwrap();
        let fold_of = |f: usize| s.folds.iter().position(|fold| fold.contains(&f)).unwrap();
        for (a, b) in [(0, 2), (1, 3), (4, 6), (5, 7)] {
            assert_eq!(fold_of(a), fold_of(b), "scene split: {:?}", s.folds);
        }
        // Scenes 7 and 9 hold label 0 twice each: one per fold; so do 3 and 1 for label 1.
        assert_eq!(s.label_counts, vec![vec![2, 2, s.label_counts[0][2]], vec![2, 2, s.label_counts[1][2]]]);
        assert!(s.folds.iter().all(|f| f.len() == 4), "{:?}", s.folds);
        assert_eq!(s.frame_labels[4], vec![1, 0, 1]);
    }

    #[test]
    fn groups_of_one_frame_split_as_frames_do() {
        let mut rng = StdRng::seed_from_u64(9);
        let labels: Vec<Vec<usize>> =
            (0..60).map(|_| (0..6).filter(|_| rng.random_range(0..3) == 0).collect()).collect();
        let groups: Vec<usize> = (0..60).collect();
        assert_eq!(
            grouped_iterative_stratification(&labels, &groups, 6, 5, 2).unwrap(),
            iterative_stratification(&labels, 6, 5, 2).unwrap()
        );
    }

    #[test]
    fn bad_grouped_requests_are_errors() {
        let labels = [vec![0], vec![0], vec![1]];
        assert_eq!(
            grouped_iterative_stratification(&labels, &[0, 0, 1], 2, 3, 1),
            Err(SplitError::TooFewGroups { groups: 2, folds: 3 })
        );
        assert_eq!(
            grouped_iterative_stratification(&labels, &[0, 1], 2, 2, 1),
            Err(SplitError::GroupMismatch { frames: 3, groups: 2 })
        );
        assert_eq!(
            grouped_iterative_stratification(&[vec![0], vec![5]], &[0, 1], 2, 2, 1),
            Err(SplitError::UnknownLabel { frame: 1, label: 5, labels: 2 })
        );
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
