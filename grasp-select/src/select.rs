//! The selection pipeline: mask → points → heuristic candidates → seal and
//! clearance scores → ranking.

use nalgebra::{Isometry3, Point2, Point3, Unit, Vector3};
use parry3d::math::{Pose, Vector};
use parry3d::shape::Cuboid;
use rgbd_fusion::metrics::percentile;
use rgbd_fusion::transform::isometry_is_finite;
use rgbd_fusion::transform::to_parry_pose;
use rgbd_fusion::{CameraIntrinsics, DepthImage};

use crate::error::{GraspError, Result};
use crate::params::GraspParams;
use crate::pixels::PixelIndex;
use crate::rank::{RawCandidate, Round};
use crate::settings::{Heuristic, ObjectSettings};
use crate::sweep::container_walls;

pub use rgbd_fusion::container::{Container, OpenSide};

/// The inputs of one selection.
#[derive(Debug, Clone, Copy)]
pub struct GraspInput<'a> {
    /// Target mask, row-major, one value per depth pixel in `[0, 1]`
    /// (binary or probabilistic).
    pub mask: &'a [f32],
    /// Depth image (registered with the mask).
    pub depth: &'a DepthImage,
    /// Intrinsics of the depth image's camera.
    pub intrinsics: &'a CameraIntrinsics,
    /// Camera pose.
    pub world_from_camera: Isometry3<f64>,
    /// The container.
    pub container: &'a Container,
}

/// The parts of a candidate's score.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ScoreParts {
    /// Fraction of the cup disc supported by target points.
    pub support: f64,
    /// RMS distance of the disc points from their best-fit plane, m.
    pub plane_rms_m: f64,
    /// Points of other objects inside the swept end-effector volume,
    /// counted only when the sweep clears the container and only up to
    /// `max_blocking_points + 1`.
    pub blocking_points: usize,
    /// Whether the sweep hits the container's walls or lip.
    pub hits_container: bool,
    /// Rotary fingertip joint angle between the finger and the approach
    /// (0 = straight), rad.
    pub bend_rad: f64,
    /// Position of the heuristic in the object's order (0 = first).
    pub heuristic_rank: usize,
}

/// A suction grasp candidate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspCandidate {
    /// Contact point, world frame, m.
    pub contact_world: Point3<f64>,
    /// Direction the cup moves to touch the object (into the surface).
    pub approach_world: Unit<Vector3<f64>>,
    /// Direction the finger enters along for the checked swept volume:
    /// the approach itself, or the container's entry axis when the rotary
    /// fingertip joint bends the cup by [`ScoreParts::bend_rad`] (set by
    /// the clearance check; the approach until then).
    pub finger_axis_world: Unit<Vector3<f64>>,
    /// Which heuristic made it.
    pub heuristic: Heuristic,
    /// Ranking score (higher is better).
    pub score: f64,
    /// Score components.
    pub parts: ScoreParts,
    /// The cup seals here (support and planarity thresholds met).
    pub seals: bool,
    /// The approach is free of the container and other objects.
    pub clear: bool,
}

/// A masked pixel with depth.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TargetPoint {
    /// Row-major pixel index.
    pub(crate) pixel: usize,
    /// The point in the camera frame.
    pub(crate) camera: Point3<f64>,
    /// The point in the container frame.
    pub(crate) container: Point3<f64>,
}

pub(crate) struct Cloud {
    /// The target's masked pixels with depth.
    pub(crate) target: Vec<TargetPoint>,
    /// Pixel → index into `target`.
    pub(crate) index: PixelIndex,
    /// Other objects' valid points (container frame), subsampled; points on the
    /// container's walls and floor are left out (the walls are checked as
    /// boxes).
    pub(crate) others: Vec<Point3<f64>>,
    /// The surface the seal estimate sees (container frame): the points of
    /// the whole mask ([`crate::SealModel::seal_on_full_mask`]) or of the eroded
    /// one.
    pub(crate) surface: Vec<Point3<f64>>,
    /// Pixel → index into `surface`.
    pub(crate) surface_index: PixelIndex,
}

/// Erodes `mask` (`w × h`) by `radius` pixels (8-neighbourhood); only its
/// bounding box `(x0, y0, x1, y1)` (inclusive) can change.
fn erode(
    mask: &[bool],
    w: usize,
    h: usize,
    (x0, y0, x1, y1): (usize, usize, usize, usize),
    radius: usize,
) -> Vec<bool> {
    let mut m = mask.to_vec();
    if radius == 0 {
        return m;
    }
    let mut src = m.clone();
    for _ in 0..radius {
        src[y0 * w..(y1 + 1) * w].copy_from_slice(&m[y0 * w..(y1 + 1) * w]);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let i = y * w + x;
                if !src[i] {
                    continue;
                }
                let edge = x == 0 || y == 0 || x + 1 == w || y + 1 == h;
                m[i] = !edge
                    && src[i - 1]
                    && src[i + 1]
                    && src[i - w]
                    && src[i + w]
                    && src[i - w - 1]
                    && src[i - w + 1]
                    && src[i + w - 1]
                    && src[i + w + 1];
            }
        }
    }
    m
}

/// Normal at a pixel from the cross product of neighbouring points (camera
/// frame, facing the camera).
fn pixel_normal(depth: &DepthImage, cam: &CameraIntrinsics, x: u32, y: u32) -> Option<Vector3<f64>> {
    let r = 2;
    let p = |x: u32, y: u32| depth.get(x, y).map(|z| cam.back_project(Point2::new(x as f64, y as f64), z as f64));
    let (xl, xr) = (x.checked_sub(r)?, x + r);
    let (yu, yd) = (y.checked_sub(r)?, y + r);
    let (l, rr, u, d) = (p(xl, y)?, p(xr, y)?, p(x, yu)?, p(x, yd)?);
    let n = (rr - l).cross(&(d - u));
    let n = n.try_normalize(1e-12)?;
    let c = p(x, y)?;
    Some(if n.dot(&c.coords) > 0.0 { -n } else { n })
}

pub(crate) struct Ctx<'a> {
    pub(crate) input: &'a GraspInput<'a>,
    pub(crate) params: &'a GraspParams,
    pub(crate) cloud: Cloud,
    pub(crate) container_from_world: Isometry3<f64>,
    pub(crate) camera_from_container: Isometry3<f64>,
    /// The mask of the surface the seal estimate sees (see
    /// [`Cloud::surface`]).
    pub(crate) surface_mask: Vec<bool>,
    /// The container's walls (and shelf lip) as boxes, container frame.
    pub(crate) walls: Vec<(Pose, Cuboid)>,
}

impl Ctx<'_> {
    pub(crate) fn world(&self, p_cont: &Point3<f64>) -> Point3<f64> {
        self.input.container.world_from_container * p_cont
    }

    /// Approach (container frame) along −normal, with the shelf's clamp of
    /// the normal's upward component to ≥ 0.
    pub(crate) fn approach_from_normal(&self, n_cont: Vector3<f64>) -> Option<Unit<Vector3<f64>>> {
        let mut n = n_cont;
        if self.input.container.open_side == OpenSide::Front {
            n.z = n.z.max(0.0);
        }
        Unit::try_new(-n, 1e-9)
    }

    pub(crate) fn normal_cont(&self, pixel: usize) -> Option<Vector3<f64>> {
        let w = self.input.depth.width() as usize;
        let n = pixel_normal(self.input.depth, self.input.intrinsics, (pixel % w) as u32, (pixel / w) as u32)?;
        Some(self.container_from_world.rotation * (self.input.world_from_camera.rotation * n))
    }

    fn top(&self, high: bool, object_height: f64) -> Option<(Point3<f64>, Unit<Vector3<f64>>)> {
        let pts: Vec<Point3<f64>> = self.cloud.target.iter().map(|t| t.container).collect();
        let (cx, cy) = if high {
            let fraction = self.params.heuristics.top_height_fraction;
            let sel: Vec<&Point3<f64>> = pts.iter().filter(|p| p.z >= fraction * object_height).collect();
            let wsum: f64 = sel.iter().map(|p| p.z.max(1e-6)).sum();
            if sel.is_empty() || wsum <= 0.0 {
                return None;
            }
            (
                sel.iter().map(|p| p.x * p.z.max(1e-6)).sum::<f64>() / wsum,
                sel.iter().map(|p| p.y * p.z.max(1e-6)).sum::<f64>() / wsum,
            )
        } else {
            let n = pts.len() as f64;
            (pts.iter().map(|p| p.x).sum::<f64>() / n, pts.iter().map(|p| p.y).sum::<f64>() / n)
        };
        // Snap to the nearest masked point in XY.
        let snap = pts.iter().min_by(|a, b| {
            ((a.x - cx).powi(2) + (a.y - cy).powi(2)).total_cmp(&((b.x - cx).powi(2) + (b.y - cy).powi(2)))
        })?;
        let h = &self.params.heuristics;
        let near: Vec<&Point3<f64>> =
            pts.iter().filter(|p| (p.x - snap.x).hypot(p.y - snap.y) <= h.top_snap_radius_m).collect();
        let mut hs: Vec<f64> = near.iter().map(|p| p.z).collect();
        let h90 = percentile(&mut hs, 0.9);
        let top: Vec<&&Point3<f64>> = near.iter().filter(|p| (p.z - h90).abs() <= h.top_band_m).collect();
        let n = top.len() as f64;
        let c = Point3::new(
            top.iter().map(|p| p.x).sum::<f64>() / n,
            top.iter().map(|p| p.y).sum::<f64>() / n,
            top.iter().map(|p| p.z).sum::<f64>() / n,
        );
        Some((c, -Vector3::z_axis()))
    }

    fn center(&self) -> Option<(Point3<f64>, Unit<Vector3<f64>>)> {
        let w = self.input.depth.width() as usize;
        let n = self.cloud.target.len() as f64;
        let (mx, my) =
            self.cloud.target.iter().fold((0.0, 0.0), |(a, b), t| (a + (t.pixel % w) as f64, b + (t.pixel / w) as f64));
        let (cx, cy) = ((mx / n).round() as i64, (my / n).round() as i64);
        let mut sum = Vector3::zeros();
        let mut nsum = Vector3::zeros();
        let mut k = 0.0;
        for t in &self.cloud.target {
            let (x, y) = ((t.pixel % w) as i64, (t.pixel / w) as i64);
            let r = self.params.heuristics.center_window_px as i64;
            let inside = x >= cx - r && x < cx + r && y >= cy - r && y < cy + r;
            if let Some(nn) = inside.then(|| self.normal_cont(t.pixel)).flatten() {
                sum += t.container.coords;
                nsum += nn;
                k += 1.0;
            }
        }
        if k == 0.0 {
            return None;
        }
        Some((Point3::from(sum / k), self.approach_from_normal(nsum / k)?))
    }
}

/// Sizes agree, the mask and poses are finite and the parameters valid.
fn check_input(input: &GraspInput<'_>, params: &GraspParams) -> Result<()> {
    let (w, h) = (input.depth.width() as usize, input.depth.height() as usize);
    if input.mask.len() != w * h {
        return Err(GraspError::SizeMismatch(format!("mask has {} values, depth is {w}x{h}", input.mask.len())));
    }
    if (input.intrinsics.width() as usize, input.intrinsics.height() as usize) != (w, h) {
        return Err(GraspError::SizeMismatch("intrinsics do not match the depth image".into()));
    }
    if input.mask.iter().any(|m| !m.is_finite()) {
        return Err(GraspError::NonFinite("mask".into()));
    }
    if !isometry_is_finite(&input.world_from_camera) || !isometry_is_finite(&input.container.world_from_container) {
        return Err(GraspError::NonFinite("pose".into()));
    }
    params.validate()
}

/// The inclusive bounding box `(x0, y0, x1, y1)` of the set pixels of a
/// row-major mask `w` wide, `None` when none is set.
fn mask_bounds(mask: &[bool], w: usize) -> Option<(usize, usize, usize, usize)> {
    if w == 0 {
        return None;
    }
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for (y, row) in mask.chunks_exact(w).enumerate() {
        if let (Some(a), Some(b)) = (row.iter().position(|&v| v), row.iter().rposition(|&v| v)) {
            (x0, x1, y0, y1) = (x0.min(a), x1.max(b), y0.min(y), y1.max(y));
        }
    }
    (x0 <= x1).then_some((x0, y0, x1, y1))
}

/// Back-projection of depth pixels into the container frame: per-column and
/// per-row ray components for distortion-free cameras (cheaper per point
/// than [`CameraIntrinsics::back_project`]), and the container-from-camera
/// transform as matrix + translation (cheaper than the quaternion form).
struct Projector<'a> {
    cam: &'a CameraIntrinsics,
    ray_x: Vec<f64>,
    ray_y: Vec<f64>,
    plain: bool,
    rotation: nalgebra::Matrix3<f64>,
    translation: Vector3<f64>,
}

impl<'a> Projector<'a> {
    fn new(cam: &'a CameraIntrinsics, w: usize, h: usize, container_from_camera: &Isometry3<f64>) -> Self {
        Self {
            cam,
            ray_x: (0..w).map(|x| (x as f64 - cam.cx()) / cam.fx()).collect(),
            ray_y: (0..h).map(|y| (y as f64 - cam.cy()) / cam.fy()).collect(),
            plain: cam.distortion().is_none(),
            rotation: container_from_camera.rotation.to_rotation_matrix().into_inner(),
            translation: container_from_camera.translation.vector,
        }
    }

    /// Pixel `(x, y)` at depth `z` (pixel centres): the point in the camera
    /// and in the container frame.
    #[inline]
    fn point(&self, x: usize, y: usize, z: f32) -> (Point3<f64>, Point3<f64>) {
        let pc = if self.plain {
            Point3::new(self.ray_x[x] * z as f64, self.ray_y[y] * z as f64, z as f64)
        } else {
            self.cam.back_project(Point2::new(x as f64, y as f64), z as f64)
        };
        (pc, Point3::from(self.rotation * pc.coords + self.translation))
    }
}

/// The target's points (the eroded `mask`) and the surface the seal
/// estimate sees (`surface_mask`) inside the bounding box `(x0, y0, x1, y1)`,
/// into `cloud`.
fn add_target_points(
    cloud: &mut Cloud,
    depth: &[f32],
    (mask, surface_mask): (&[bool], &[bool]),
    bounds: (usize, usize, usize, usize),
    projector: &Projector<'_>,
    floor_margin_m: f64,
) {
    let w = projector.ray_x.len();
    let (bx0, by0, bx1, by1) = bounds;
    for y in by0..=by1 {
        for x in bx0..=bx1 {
            let i = y * w + x;
            let (z, surface) = (depth[i], surface_mask[i]);
            if z <= 0.0 || !(surface || mask[i]) {
                continue;
            }
            let (pc, q) = projector.point(x, y, z);
            if q.z < floor_margin_m {
                // The container's floor seen through or past the target
                // (a transparent object, a mask bleeding onto the floor).
                continue;
            }
            if surface {
                cloud.surface_index.set(x, y, cloud.surface.len() as u32);
                cloud.surface.push(q);
            }
            if mask[i] {
                cloud.index.set(x, y, cloud.target.len() as u32);
                cloud.target.push(TargetPoint { pixel: i, camera: pc, container: q });
            }
        }
    }
}

/// Other objects' points, every other pixel in both directions, outside the
/// target's unrestricted mask `raw`. They lie inside the container, clear of
/// its walls (which the capsule-vs-wall test covers); points on or beyond the
/// walls, floor, shelf ceiling, or in front of a shelf bin's opening are the
/// container or its surroundings.
fn other_points(
    depth: &[f32],
    raw: &[bool],
    container: &Container,
    projector: &Projector<'_>,
    wall_margin_m: f64,
) -> Vec<Point3<f64>> {
    let (w, h) = (projector.ray_x.len(), projector.ray_y.len());
    let half = container.size_m * 0.5;
    let shelf = container.open_side == OpenSide::Front;
    let margin = wall_margin_m;
    let front = if shelf { -half.x } else { -half.x + margin };
    let mut others = Vec::new();
    for y in (0..h).step_by(2) {
        for x in (0..w).step_by(2) {
            let i = y * w + x;
            let z = depth[i];
            if z <= 0.0 || raw[i] {
                continue;
            }
            let (_, q) = projector.point(x, y, z);
            let inside = q.z > margin
                && q.y.abs() < half.y - margin
                && q.x < half.x - margin
                && q.x > front
                && (!shelf || q.z < container.size_m.z - margin);
            if inside {
                others.push(q);
            }
        }
    }
    others
}

/// The container's walls (and shelf lip) as parry boxes, container frame.
fn wall_boxes(container: &Container) -> Vec<(Pose, Cuboid)> {
    container_walls(container)
        .into_iter()
        .map(|(c, hh)| {
            (
                to_parry_pose(&Isometry3::from(nalgebra::Translation3::from(c))),
                Cuboid::new(Vector::new(hh.x as f32, hh.y as f32, hh.z as f32)),
            )
        })
        .collect()
}

/// Checks the input and builds the selection context: the eroded mask, the
/// target's and the other objects' points, the container's walls, the
/// heuristic order and the object height.
fn prepare<'a>(
    input: &'a GraspInput<'a>,
    object: &ObjectSettings,
    params: &'a GraspParams,
) -> Result<(Ctx<'a>, Vec<Heuristic>, f64)> {
    let (w, h) = (input.depth.width() as usize, input.depth.height() as usize);
    check_input(input, params)?;
    let raw: Vec<bool> = input.mask.iter().map(|&m| m >= params.mask_threshold).collect();
    // Target and surface points lie inside the mask's bounding box.
    let bounds = mask_bounds(&raw, w).ok_or(GraspError::EmptyMask)?;
    let mut mask = erode(&raw, w, h, bounds, object.erode_px);
    if !mask.iter().any(|&b| b) {
        mask = raw.clone();
    }
    let container_from_world = input.container.world_from_container.inverse();
    let container_from_camera = container_from_world * input.world_from_camera;
    let full_surface = params.seal.seal_on_full_mask && object.erode_px > 0;
    let projector = Projector::new(input.intrinsics, w, h, &container_from_camera);
    let depth = input.depth.as_slice();
    let (bx0, by0, bx1, by1) = bounds;
    let mut cloud = Cloud {
        target: Vec::new(),
        index: PixelIndex::new(bx0, by0, bx1, by1),
        others: other_points(depth, &raw, input.container, &projector, params.clearance.wall_margin_m),
        surface: Vec::new(),
        surface_index: PixelIndex::new(bx0, by0, bx1, by1),
    };
    let surface = if full_surface { &raw } else { &mask };
    add_target_points(&mut cloud, depth, (&mask, surface), bounds, &projector, params.seal.floor_margin_m);
    if cloud.target.is_empty() {
        return Err(GraspError::NoValidDepth);
    }
    let mut hs: Vec<f64> = cloud.target.iter().map(|t| t.container.z).collect();
    let object_height = percentile(&mut hs, 0.9);
    let order = object.heuristics.clone().unwrap_or_else(|| match input.container.open_side {
        OpenSide::Front if object_height < params.heuristics.low_object_m => vec![Heuristic::Top, Heuristic::Center],
        OpenSide::Front | OpenSide::Top => vec![Heuristic::Center, Heuristic::Top],
    });
    let walls = wall_boxes(input.container);
    let surface_mask = if full_surface { raw } else { mask };
    let camera_from_container = container_from_camera.inverse();
    let ctx = Ctx { input, params, cloud, container_from_world, camera_from_container, surface_mask, walls };
    Ok((ctx, order, object_height))
}

/// Selects ranked suction grasps for one target.
///
/// With [`GraspParams::use_seal_score`] (default) only candidates whose cup
/// seals and whose approach is clear are returned, best first. Without it,
/// the robot's plain heuristics: every candidate in heuristic order.
///
/// # Errors
/// [`GraspError::SizeMismatch`] / [`GraspError::NonFinite`] for bad input,
/// [`GraspError::EmptyMask`], [`GraspError::NoValidDepth`],
/// [`GraspError::NoSeal`] (e.g. an object narrower than the cup),
/// [`GraspError::AllBlocked`].
pub fn select_grasps(
    input: &GraspInput<'_>,
    object: &ObjectSettings,
    params: &GraspParams,
) -> Result<Vec<GraspCandidate>> {
    let (ctx, order, object_height) = prepare(input, object, params)?;
    let (w, h) = (input.depth.width() as usize, input.depth.height() as usize);
    let (depth, cam) = (input.depth.as_slice(), input.intrinsics);
    let mut raw_candidates: Vec<RawCandidate> = Vec::new();
    for (rank, hh) in order.iter().enumerate() {
        let c = match hh {
            Heuristic::Top => ctx.top(object.top_grasp_high, object_height),
            Heuristic::Center => ctx.center(),
            Heuristic::SealSearch | Heuristic::Given => None,
        };
        if let Some((p, a)) = c {
            raw_candidates.push(RawCandidate { heuristic: *hh, rank, contact: p, approach: a });
        }
    }
    if !params.use_seal_score {
        let mut out: Vec<GraspCandidate> = raw_candidates.into_iter().map(|r| ctx.scored(r)).collect();
        out.iter_mut().for_each(|c| ctx.check_clearance(c));
        return Ok(out);
    }
    let n = ctx.cloud.target.len();
    // Uniform samples of the surface, then its most interior points
    // (where a cup disc fits best), `interior_spacing_m` apart at the
    // median depth.
    let step = (n / params.search.seal_search_samples.max(1)).max(1);
    let mut ks: Vec<usize> = (step / 2..n).step_by(step).collect();
    if params.search.interior_samples > 0 {
        let mut zs: Vec<f64> = ctx.cloud.target.iter().map(|t| t.camera.z).collect();
        let z_med = percentile(&mut zs, 0.5).max(0.05);
        let spacing_px = (params.search.interior_spacing_m * cam.fx() / z_med).round().max(1.0) as usize;
        let interior = crate::interior::interior_pixels(
            &ctx.cloud.index,
            depth,
            w,
            h,
            params.search.depth_step_m as f32,
            params.search.interior_samples,
            spacing_px,
        );
        ks.extend(interior.into_iter().map(|i| ctx.cloud.index.get((i % w) as i64, (i / w) as i64) as usize));
    }
    ctx.seal_search(&ks, order.len(), &mut raw_candidates);
    let mut round = ctx.rank(raw_candidates);
    if round.kept.is_empty() && params.search.fallback_samples > 0 {
        // Nothing clear and sealing: search the surface densely (narrow
        // faces and crowded objects have few good spots).
        let step = (n / params.search.fallback_samples).max(1);
        let ks: Vec<usize> = (step / 3..n).step_by(step).collect();
        let mut more = Vec::new();
        ctx.seal_search(&ks, order.len(), &mut more);
        let second = ctx.rank(more);
        round = Round {
            kept: second.kept,
            sealing: round.sealing + second.sealing,
            best_support: round.best_support.max(second.best_support),
        };
    }
    if round.sealing == 0 {
        return Err(GraspError::NoSeal { best_support: round.best_support, required: params.seal.min_support });
    }
    if round.kept.is_empty() {
        return Err(GraspError::AllBlocked { candidates: round.sealing });
    }
    Ok(round.kept)
}

/// Scores grasps the caller proposes (e.g. from a learned grasp network or
/// a teleoperator) with the same seal estimate and swept-volume clearance
/// check that [`select_grasps`] applies to its own candidates, in the given
/// order: each comes back with [`Heuristic::Given`], its score parts, and
/// `seals` / `clear` set (nothing is dropped or re-ranked).
/// `contact_world` is the point the cup touches, `approach_world` the
/// direction it moves in (normalised here).
///
/// # Errors
/// The input errors of [`select_grasps`], and [`GraspError::NonFinite`] for
/// a non-finite or zero-length grasp.
pub fn evaluate_grasps(
    input: &GraspInput<'_>,
    object: &ObjectSettings,
    params: &GraspParams,
    grasps: &[(Point3<f64>, Vector3<f64>)],
) -> Result<Vec<GraspCandidate>> {
    let (ctx, _, _) = prepare(input, object, params)?;
    let cfw = ctx.container_from_world;
    grasps
        .iter()
        .map(|(p, a)| {
            let approach = Unit::try_new(cfw.rotation * a, 1e-12)
                .filter(|a| a.iter().chain(p.iter()).all(|v| v.is_finite()))
                .ok_or_else(|| GraspError::NonFinite("grasp contact or approach".into()))?;
            let mut c = ctx.scored(RawCandidate { heuristic: Heuristic::Given, rank: 0, contact: cfw * p, approach });
            ctx.check_clearance(&mut c);
            Ok(c)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::mask_bounds;

    #[test]
    fn mask_bounds_are_the_inclusive_box_of_the_set_pixels() {
        // 5 x 4 mask with pixels set at (1, 1), (3, 1) and (2, 2).
        let mut mask = vec![false; 20];
        for (x, y) in [(1, 1), (3, 1), (2, 2)] {
            mask[y * 5 + x] = true;
        }
        assert_eq!(mask_bounds(&mask, 5), Some((1, 1, 3, 2)));
        mask[19] = true; // (4, 3), the last pixel
        assert_eq!(mask_bounds(&mask, 5), Some((1, 1, 4, 3)));
        assert_eq!(mask_bounds(&[false; 20], 5), None);
        assert_eq!(mask_bounds(&[], 0), None);
    }
}
