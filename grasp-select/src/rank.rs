//! Scoring and ranking of candidates: seal-search proposals, the seal
//! estimate with recentring, the clearance check, and the best sealing,
//! clear candidates of a round.

use nalgebra::{Point3, Unit, Vector3};

use crate::select::{Ctx, GraspCandidate, OpenSide, ScoreParts};
use crate::settings::Heuristic;

/// A proposed grasp before scoring: (heuristic, its rank in the object's
/// order, contact, approach), container frame.
/// A proposed grasp before scoring.
pub(crate) struct RawCandidate {
    /// What proposed it.
    pub(crate) heuristic: Heuristic,
    /// Its heuristic's place in the object's order (seal search: after them).
    pub(crate) rank: usize,
    /// Contact point, container frame.
    pub(crate) contact: Point3<f64>,
    /// Approach direction, container frame.
    pub(crate) approach: Unit<Vector3<f64>>,
}

/// The outcome of scoring one set of candidates.
pub(crate) struct Round {
    /// Clear, sealing candidates, best first (at most `max_candidates`).
    pub(crate) kept: Vec<GraspCandidate>,
    /// Number of sealing candidates.
    pub(crate) sealing: usize,
    /// Best cup-disc support among all candidates.
    pub(crate) best_support: f64,
}

impl Ctx<'_> {
    /// Seal-search candidates at the target points `ks` (indices into the
    /// cloud): approach against the pixel normal, refit to the plane under
    /// the cup, and the preferred axes when the surface faces one.
    pub(crate) fn seal_search(&self, ks: &[usize], rank: usize, out: &mut Vec<RawCandidate>) {
        let params = self.params;
        // The end effector's preferred approach axes (container frame):
        // straight down, and into the shelf through its opening.
        let mut axes = vec![-Vector3::z_axis()];
        if self.input.container.open_side == OpenSide::Front {
            axes.push(Vector3::x_axis());
        }
        let max_tilt = params.search.max_axis_tilt_rad.cos();
        for &k in ks {
            let t = &self.cloud.target[k];
            if let Some(a) = self.normal_cont(t.pixel).and_then(|nn| self.approach_from_normal(nn)) {
                let (c, a) = if params.search.refine_on_plane {
                    self.refine_on_plane(&t.container, &a).unwrap_or((t.container, a))
                } else {
                    (t.container, a)
                };
                out.push(RawCandidate { heuristic: Heuristic::SealSearch, rank, contact: c, approach: a });
                // A suction cup complies with a tilted surface: also try the
                // preferred axes when the surface faces one of them.
                for ax in &axes {
                    if a.dot(ax) >= max_tilt && a.dot(ax) < 1.0 - 1e-9 {
                        out.push(RawCandidate {
                            heuristic: Heuristic::SealSearch,
                            rank,
                            contact: t.container,
                            approach: *ax,
                        });
                    }
                }
            }
        }
    }

    /// The candidate with its seal estimate and score (clearance unchecked).
    pub(crate) fn scored(&self, raw: RawCandidate) -> GraspCandidate {
        let RawCandidate { heuristic, rank, contact: mut p, approach: a } = raw;
        let params = self.params;
        let cwr = self.input.container.world_from_container.rotation;
        let mut est = self.seal(&p, &a);
        // Seal search may slide the cup towards the middle of the area that
        // supports it (a narrow face, a disc half over an edge).
        if heuristic == Heuristic::SealSearch {
            for _ in 0..params.seal.recentre_steps {
                let Some(centroid) = est.centroid.filter(|_| est.support < 1.0 && est.support >= 0.3) else { break };
                let moved = self.seal(&centroid, &a);
                if moved.support <= est.support {
                    break;
                }
                (p, est) = (centroid, moved);
            }
        }
        let (support, rms) = (est.support, est.plane_rms_m);
        let seals = support >= params.seal.min_support && rms <= params.seal.max_plane_rms_m;
        let score = support - 10.0 * rms - 0.02 * rank as f64;
        let approach_world = Unit::new_normalize(cwr * a.into_inner());
        GraspCandidate {
            contact_world: self.world(&p),
            approach_world,
            finger_axis_world: approach_world,
            heuristic,
            score,
            parts: ScoreParts {
                support,
                plane_rms_m: rms,
                blocking_points: 0,
                hits_container: false,
                bend_rad: 0.0,
                heuristic_rank: rank,
            },
            seals,
            clear: false,
        }
    }

    /// Fills in the candidate's clearance (swept volume) fields.
    pub(crate) fn check_clearance(&self, c: &mut GraspCandidate) {
        let p = self.container_from_world * c.contact_world;
        let a = Unit::new_normalize(self.container_from_world.rotation * c.approach_world.into_inner());
        let cl = self.clearance(&p, &a);
        c.parts.blocking_points = cl.blocking;
        c.parts.hits_container = cl.hits_container;
        c.parts.bend_rad = cl.bend_rad;
        let cwr = self.input.container.world_from_container.rotation;
        c.finger_axis_world = Unit::new_normalize(cwr * cl.finger_axis.into_inner());
        c.clear = cl.is_clear(self.params);
    }

    /// Scores the candidates, keeps the sealing ones best first and checks
    /// their clearance until `max_candidates` are clear.
    pub(crate) fn rank(&self, raw: Vec<RawCandidate>) -> Round {
        let mut out: Vec<GraspCandidate> = raw.into_iter().map(|r| self.scored(r)).collect();
        let best_support = out.iter().map(|c| c.parts.support).fold(0.0, f64::max);
        out.retain(|c| c.seals);
        out.sort_by(|a, b| b.score.total_cmp(&a.score));
        let sealing = out.len();
        let mut kept = Vec::new();
        for mut c in out {
            self.check_clearance(&mut c);
            if c.clear {
                kept.push(c);
                if kept.len() >= self.params.search.max_candidates {
                    break;
                }
            }
        }
        Round { kept, sealing, best_support }
    }
}
