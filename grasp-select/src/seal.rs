//! The suction-cup seal estimate of a candidate (disc support and plane
//! fit) and the plane refit of seal-search candidates.

use nalgebra::{Matrix3, Point3, Unit, Vector3};

use crate::pixels::PixelIndex;
use crate::select::Ctx;

/// Grid steps across the cup disc's diameter for the seal estimate: a
/// square grid of spacing `cup_radius_m / 8`, about π · 8² ≈ 200 samples
/// inside the disc.
pub(crate) const DISC_GRID: usize = 16;

impl Ctx<'_> {
    /// Cup-disc support and plane RMS of a candidate (container frame).
    ///
    /// The disc (radius `cup_radius_m`, plane ⊥ approach through the
    /// contact) is sampled on a square grid ([`DISC_GRID`] steps across). A
    /// sample is supported when the observed surface crosses the approach
    /// line through it within `support_band_m` of the disc — the point
    /// `support_band_m` outside the disc is in front of the surface the
    /// camera sees there and the point as far inside is behind it (a
    /// z-buffer test against the depth image) — and the pixel on the
    /// sample's line of sight is the target's. So a sample hanging over an
    /// edge is unsupported whatever the camera sees behind it, and a
    /// sample hidden by another object is unsupported too: from one view
    /// the selector cannot tell. The z-buffer test allows
    /// `depth_tolerance_m` of depth noise. With `missing_depth_supports` a masked
    /// pixel without depth supports its sample (the mask says the object is
    /// there; the sensor did not measure it). The RMS is that of the
    /// supporting samples' surface points from their plane.
    pub(crate) fn seal(&self, c: &Point3<f64>, a: &Unit<Vector3<f64>>) -> SealEstimate {
        let p = self.params;
        let n = -a.into_inner();
        let r = p.tool.cup_radius_m;
        let band = p.seal.support_band_m;
        let cam = self.input.intrinsics;
        let (w, h) = (cam.width() as i64, cam.height() as i64);
        let camera_from_container = self.camera_from_container;
        let c_cam = camera_from_container * c;
        let t = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        let u = n.cross(&t).normalize();
        let v = n.cross(&u);
        let rot = camera_from_container.rotation;
        let (cu, cv, cn) = (rot * u, rot * v, rot * n);
        let depth = self.input.depth.as_slice();
        let pixel = |q: &Point3<f64>| -> Option<(i64, i64, usize)> {
            let px = cam.project(q)?;
            let (x, y) = (px.x.round() as i64, px.y.round() as i64);
            (x >= 0 && y >= 0 && x < w && y < h).then(|| (x, y, (y * w + x) as usize))
        };
        // In front of the observed surface (or where nothing was measured).
        let tau = p.seal.depth_tolerance_m;
        let in_front =
            |q: &Point3<f64>| pixel(q).is_none_or(|(_, _, i)| depth[i] <= 0.0 || q.z < depth[i] as f64 + tau);
        // A masked pixel without depth that may stand for the surface.
        let masked_hole = |i: usize| p.seal.missing_depth_supports && self.surface_mask[i] && depth[i] <= 0.0;
        let behind = |q: &Point3<f64>| {
            pixel(q).is_some_and(|(_, _, i)| if depth[i] > 0.0 { q.z > depth[i] as f64 - tau } else { masked_hole(i) })
        };
        let step = r / (DISC_GRID as f64 / 2.0);
        let half = (DISC_GRID / 2) as i64;
        let (mut total, mut covered, mut unmeasured) = (0usize, 0usize, 0usize);
        let mut disc = Vec::with_capacity(DISC_GRID * DISC_GRID);
        for iv in -half..=half {
            for iu in -half..=half {
                let (du, dv) = (iu as f64 * step, iv as f64 * step);
                if du * du + dv * dv > r * r {
                    continue;
                }
                total += 1;
                let s_cam = c_cam + cu * du + cv * dv;
                let Some((x, y, i)) = pixel(&s_cam) else { continue };
                let k = self.cloud.surface_index.get(x, y);
                if k == PixelIndex::NONE {
                    unmeasured += masked_hole(i) as usize;
                    continue;
                }
                let (outside, inside) = (s_cam + cn * band, s_cam - cn * band);
                if in_front(&outside) && behind(&inside) {
                    covered += 1;
                    disc.push(self.cloud.surface[k as usize]);
                }
            }
        }
        let centroid = mean(&disc).map(Point3::from);
        // Unmeasured samples count up to `max_unmeasured_support` of the disc.
        let total = total.max(1) as f64;
        let unmeasured = (unmeasured as f64 / total).min(p.seal.max_unmeasured_support);
        SealEstimate { support: covered as f64 / total + unmeasured, plane_rms_m: plane_rms(&disc), centroid }
    }

    /// Re-fits a seal-search candidate to the surface under its cup: the
    /// least-squares plane of the target points within the cup radius gives
    /// the approach (against its normal, with the shelf's clamp) and the
    /// contact (projected onto it). A per-pixel normal on noisy depth tilts
    /// the disc off the surface; the plane over the whole disc does not.
    /// `None` (keep the candidate) with fewer than 10 points or a refit
    /// more than 75° off (the per-pixel normal of a noisy sensor can be
    /// that far off; a refit across an edge fails the seal check anyway).
    pub(crate) fn refine_on_plane(
        &self,
        c: &Point3<f64>,
        a: &Unit<Vector3<f64>>,
    ) -> Option<(Point3<f64>, Unit<Vector3<f64>>)> {
        let r = self.params.tool.cup_radius_m;
        let cam = self.input.intrinsics;
        let c_cam = self.camera_from_container * c;
        let uv = cam.project(&c_cam)?;
        let footprint = c_cam.z.max(0.05) / cam.fx();
        let rad = ((r / footprint) * 1.2 + 2.0).min(400.0) as i64;
        let (w, h) = (cam.width() as i64, cam.height() as i64);
        let (u0, v0) = (uv.x.round() as i64, uv.y.round() as i64);
        let mut pts = Vec::new();
        // Every other pixel is plenty for a plane once the disc spans
        // more than ~16 pixels.
        let stride = if rad >= 8 { 2 } else { 1 };
        for y in ((v0 - rad).max(0)..=(v0 + rad).min(h - 1)).step_by(stride) {
            for x in ((u0 - rad).max(0)..=(u0 + rad).min(w - 1)).step_by(stride) {
                let k = self.cloud.surface_index.get(x, y);
                if k == PixelIndex::NONE {
                    continue;
                }
                let q = self.cloud.surface[k as usize];
                if (q - c).norm_squared() <= r * r {
                    pts.push(q);
                }
            }
        }
        if pts.len() < 10 {
            return None;
        }
        let fit = PlaneFit::of(&pts)?;
        let mut n = fit.normal;
        if n.dot(&a.into_inner()) > 0.0 {
            n = -n;
        }
        let a_new = self.approach_from_normal(n)?;
        if a_new.dot(a) < (75f64).to_radians().cos() {
            return None;
        }
        let c_new = c - n * (c.coords - fit.mean).dot(&n);
        Some((c_new, a_new))
    }
}

/// The seal estimate of one cup placement.
pub(crate) struct SealEstimate {
    /// Fraction of the disc samples supported.
    pub(crate) support: f64,
    /// RMS of the supporting surface points from their plane, m.
    pub(crate) plane_rms_m: f64,
    /// Mean of the supporting surface points (container frame).
    pub(crate) centroid: Option<Point3<f64>>,
}

/// Least-squares plane of a point set.
struct PlaneFit {
    /// Centroid.
    mean: Vector3<f64>,
    /// Unit normal (eigenvector of the smallest covariance eigenvalue).
    normal: Vector3<f64>,
    /// RMS distance of the points from the plane.
    rms: f64,
}

impl PlaneFit {
    /// `None` for fewer than 3 points.
    fn of(pts: &[Point3<f64>]) -> Option<PlaneFit> {
        if pts.len() < 3 {
            return None;
        }
        let n = pts.len() as f64;
        let mean = mean(pts)?;
        let mut cov = Matrix3::zeros();
        for p in pts {
            let d = p.coords - mean;
            cov += d * d.transpose();
        }
        let eig = (cov / n).symmetric_eigen();
        let (imin, &lmin) = eig.eigenvalues.iter().enumerate().min_by(|x, y| x.1.total_cmp(y.1))?;
        Some(PlaneFit { mean, normal: eig.eigenvectors.column(imin).into_owned(), rms: lmin.max(0.0).sqrt() })
    }
}

/// Mean of a point set (`None` when empty).
fn mean(pts: &[Point3<f64>]) -> Option<Vector3<f64>> {
    (!pts.is_empty()).then(|| pts.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / pts.len() as f64)
}

/// RMS distance of points from their least-squares plane (0 for < 3 points).
fn plane_rms(pts: &[Point3<f64>]) -> f64 {
    PlaneFit::of(pts).map_or(0.0, |f| f.rms)
}
