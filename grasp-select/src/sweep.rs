//! The end effector's swept volume and its clearance against the container
//! and the other objects.
//!
//! The NimbRo end effector is a finger on a linear axis with a rotary joint
//! before the suction cup, so the cup can point up to
//! [`crate::ToolGeometry::max_bend_rad`] away from the finger. A candidate is
//! reached either **straight** (finger along the approach, swept back
//! [`crate::ToolGeometry::sweep_length_m`]) or **bent** (the cup's last
//! [`crate::ToolGeometry::cup_length_m`] along the approach, the finger entering
//! along the container's entry axis: into a shelf bin horizontally through
//! its opening, into a tote from above). The first clear one is used.

use nalgebra::{Point3, Unit, Vector3};
use parry3d::math::{Pose, Vector};
use parry3d::shape::Capsule;

use crate::params::GraspParams;
use crate::select::{Container, Ctx, OpenSide};

/// Result of the clearance check of one candidate (container frame).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Clearance {
    /// Other objects' points inside the swept volume.
    pub blocking: usize,
    /// The swept volume hits the container's walls or lip.
    pub hits_container: bool,
    /// Direction the finger moves in (container frame).
    pub finger_axis: Unit<Vector3<f64>>,
    /// Angle of the rotary joint between finger and approach, rad.
    pub bend_rad: f64,
}

impl Clearance {
    pub(crate) fn is_clear(&self, params: &GraspParams) -> bool {
        !self.hits_container && self.blocking <= params.clearance.max_blocking_points
    }
}

/// Directions the finger may enter a container along (container frame),
/// preferred first: into the shelf bin through its opening (`+x`), down into
/// the tote (`−z`); then those axes tilted by `tilt` rad (shelf: yawed
/// left / right and pitched down; tote: towards each wall).
fn entry_axes(container: &Container, tilt: f64) -> Vec<Unit<Vector3<f64>>> {
    let main = match container.open_side {
        OpenSide::Front => Vector3::x_axis(),
        OpenSide::Top => -Vector3::z_axis(),
    };
    let mut out = vec![main];
    if tilt > 0.0 {
        let (c, s) = (tilt.cos(), tilt.sin());
        let tilted: Vec<Vector3<f64>> = match container.open_side {
            OpenSide::Front => {
                vec![Vector3::new(c, s, 0.0), Vector3::new(c, -s, 0.0), Vector3::new(c, 0.0, -s)]
            }
            OpenSide::Top => vec![
                Vector3::new(s, 0.0, -c),
                Vector3::new(-s, 0.0, -c),
                Vector3::new(0.0, s, -c),
                Vector3::new(0.0, -s, -c),
            ],
        };
        out.extend(tilted.into_iter().map(Unit::new_normalize));
    }
    out
}

/// Thin boxes of a container's walls (and the shelf's front lip), container
/// frame: `(centre, half extents)`.
pub(crate) fn container_walls(container: &Container) -> Vec<(Vector3<f64>, Vector3<f64>)> {
    let s = container.size_m;
    let t = 0.01;
    let mut w = vec![
        (Vector3::new(0.0, 0.0, -0.5 * t), Vector3::new(0.5 * s.x + t, 0.5 * s.y + t, 0.5 * t)),
        (Vector3::new(0.0, 0.5 * s.y + 0.5 * t, 0.5 * s.z), Vector3::new(0.5 * s.x, 0.5 * t, 0.5 * s.z)),
        (Vector3::new(0.0, -0.5 * s.y - 0.5 * t, 0.5 * s.z), Vector3::new(0.5 * s.x, 0.5 * t, 0.5 * s.z)),
        (Vector3::new(0.5 * s.x + 0.5 * t, 0.0, 0.5 * s.z), Vector3::new(0.5 * t, 0.5 * s.y, 0.5 * s.z)),
    ];
    match container.open_side {
        OpenSide::Front => {
            w.push((Vector3::new(0.0, 0.0, s.z + 0.5 * t), Vector3::new(0.5 * s.x, 0.5 * s.y, 0.5 * t)));
            w.push((Vector3::new(-0.5 * s.x + 0.005, 0.0, 0.01), Vector3::new(0.005, 0.5 * s.y, 0.01)));
        }
        OpenSide::Top => {
            w.push((Vector3::new(-0.5 * s.x - 0.5 * t, 0.0, 0.5 * s.z), Vector3::new(0.5 * t, 0.5 * s.y, 0.5 * s.z)));
        }
    }
    w
}

/// Capsules of a swept volume (container frame): axis end points, radius.
type Segments = Vec<(Point3<f64>, Point3<f64>, f64)>;

impl Ctx<'_> {
    /// Capsule axes (container frame) of the straight and, where the rotary
    /// joint allows it, the bent way of reaching contact `c` along `a`.
    fn sweeps(&self, c: &Point3<f64>, a: &Unit<Vector3<f64>>) -> Vec<(Segments, Clearance)> {
        let p = self.params;
        let container = self.input.container;
        // Start 1 cm off the surface: the cup itself touches the object.
        let start = c - a.into_inner() * 0.01;
        // The cup (radius `sweep_radius_m`) over its length, then the finger
        // (`finger_radius_m`).
        let (r_cup, r_finger) = (p.tool.sweep_radius_m, p.tool.finger_radius_m.min(p.tool.sweep_radius_m));
        let b = c - a.into_inner() * p.tool.cup_length_m.max(0.01);
        let straight_end = c - a.into_inner() * p.tool.sweep_length_m.max(p.tool.cup_length_m);
        let straight = vec![(start, b, r_cup), (b, straight_end, r_finger)];
        let unset = |axis, bend| Clearance { blocking: 0, hits_container: false, finger_axis: axis, bend_rad: bend };
        let mut out = vec![(straight, unset(*a, 0.0))];
        if p.tool.max_bend_rad <= 0.0 {
            return out;
        }
        for entry in entry_axes(container, p.clearance.max_entry_tilt_rad) {
            let bend = a.dot(&entry).clamp(-1.0, 1.0).acos();
            if bend <= 1e-3 || bend > p.tool.max_bend_rad + 1e-9 {
                continue;
            }
            // Back along the entry axis until out of the container: through
            // the front plane of a shelf bin, above a tote's rim.
            let back = -entry.into_inner();
            let t = match container.open_side {
                OpenSide::Front => (b.x + 0.5 * container.size_m.x + 0.05) / (-back.x).max(1e-6),
                OpenSide::Top => (container.size_m.z + 0.05 - b.z) / back.z.max(1e-6),
            };
            let exit = b + back * t.clamp(0.0, 2.0);
            out.push((vec![(start, b, r_cup), (b, exit, r_finger)], unset(entry, bend)));
        }
        out
    }

    /// Clearance of reaching contact `c` along `a` (container frame): the
    /// first clear way (straight before bent), else the least blocked.
    pub(crate) fn clearance(&self, c: &Point3<f64>, a: &Unit<Vector3<f64>>) -> Clearance {
        let mut best: Option<Clearance> = None;
        for (segs, mut cl) in self.sweeps(c, a) {
            let (blocking, hits) = self.segments_clearance(&segs);
            cl.blocking = blocking;
            cl.hits_container = hits;
            if cl.is_clear(self.params) {
                return cl;
            }
            let key = |k: &Clearance| (k.hits_container, k.blocking);
            if best.as_ref().is_none_or(|b| key(&cl) < key(b)) {
                best = Some(cl);
            }
        }
        best.expect("the straight sweep always exists")
    }

    /// Whether capsules around the segments (container frame) hit the
    /// container and, if they do not, how many points of other objects lie
    /// inside them (counted up to `max_blocking_points + 1`: beyond that the
    /// sweep is blocked anyway).
    fn segments_clearance(&self, segs: &[(Point3<f64>, Point3<f64>, f64)]) -> (usize, bool) {
        let hits = segs.iter().any(|&(a0, a1, rad)| {
            let cap = Capsule::new(
                Vector::new(a0.x as f32, a0.y as f32, a0.z as f32),
                Vector::new(a1.x as f32, a1.y as f32, a1.z as f32),
                rad as f32,
            );
            self.walls.iter().any(|(pose, cub)| {
                parry3d::query::intersection_test(&Pose::IDENTITY, &cap, pose, cub)
                    .map(|r| r.intersecting)
                    .unwrap_or(true)
            })
        });
        if hits {
            return (0, true);
        }
        let cap_count = self.params.clearance.max_blocking_points.saturating_add(1);
        let mut blocking = 0;
        for &(a0, a1, rad) in segs {
            let axis = a1 - a0;
            let len2 = axis.norm_squared().max(1e-12);
            let (lo, hi) = (a0.inf(&a1) - Vector3::repeat(rad), a0.sup(&a1) + Vector3::repeat(rad));
            blocking += self
                .cloud
                .others
                .iter()
                .filter(|q| q.x >= lo.x && q.y >= lo.y && q.z >= lo.z && q.x <= hi.x && q.y <= hi.y && q.z <= hi.z)
                .filter(|q| {
                    let t = ((*q - a0).dot(&axis) / len2).clamp(0.0, 1.0);
                    (*q - (a0 + axis * t)).norm() < rad
                })
                .take(cap_count - blocking.min(cap_count))
                .count();
            if blocking >= cap_count {
                break;
            }
        }
        (blocking, false)
    }
}
