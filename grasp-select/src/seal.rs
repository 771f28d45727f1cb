//! The suction-cup seal estimate of a candidate (disc support and plane
//! fit) and the plane refit of seal-search candidates.

use nalgebra::{Matrix3, Point3, Unit, Vector3};

use crate::select::Ctx;

impl Ctx<'_> {
    /// Cup-disc support and plane RMS of a candidate (container frame),
    /// from the target pixels in a window around the contact's projection:
    /// the disc (plane ⊥ approach) is split into cells of about 1.6 pixel
    /// footprints; a cell is supported when a target point within
    /// `support_band_m` of the disc plane falls into it, or — with
    /// [`GraspParams::missing_depth_supports`] — when its centre projects
    /// onto a masked pixel without depth (the mask says the object is
    /// there; the sensor did not measure it).
    pub(crate) fn seal(&self, c: &Point3<f64>, a: &Unit<Vector3<f64>>) -> (f64, f64) {
        let p = self.params;
        let n = -a.into_inner();
        let r = p.cup_radius_m;
        let (u, v) = {
            let t = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
            let u = n.cross(&t).normalize();
            (u, n.cross(&u))
        };
        let cam = self.input.intrinsics;
        let camera_from_container = self.container_from_camera.inverse();
        let c_cam = camera_from_container * c;
        let n_cam = camera_from_container.rotation * n;
        let cos = n_cam.dot(&(-c_cam.coords).normalize()).abs().max(0.3);
        let footprint = c_cam.z.max(0.05) / cam.fx();
        let cell = (1.6 * footprint / cos).max(0.002);
        let half_px = 0.5 * footprint / cos;
        let reach = r + half_px + 0.5 * cell;
        let cells = (r / cell).ceil() as i64;
        let side = (2 * cells + 1) as usize;
        let mut hit = vec![false; side * side];
        let mut disc = Vec::new();
        let (w, h) = (cam.width() as i64, cam.height() as i64);
        let Some(uv) = cam.project(&c_cam) else { return (0.0, f64::INFINITY) };
        // Scan the bounding box of the disc's projection (its rim points
        // along ±u, ±v and the diagonals, plus the pixel footprint and a
        // 2-pixel margin); a tilted disc projects to a narrow ellipse.
        let reach_px = (reach / footprint).min(400.0);
        let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = (uv.x, uv.x, uv.y, uv.y);
        for k in 0..8 {
            let ang = k as f64 * std::f64::consts::FRAC_PI_4;
            let rim = camera_from_container * (c + (u * ang.cos() + v * ang.sin()) * reach);
            match cam.project(&rim) {
                Some(px) => {
                    (x_lo, x_hi, y_lo, y_hi) = (x_lo.min(px.x), x_hi.max(px.x), y_lo.min(px.y), y_hi.max(px.y));
                }
                None => {
                    (x_lo, x_hi) = (uv.x - reach_px, uv.x + reach_px);
                    (y_lo, y_hi) = (uv.y - reach_px, uv.y + reach_px);
                    break;
                }
            }
        }
        // The octagon through the rim points misses ~8 % of the circle's
        // extent: widen by that and 2 px.
        let (mx, my) = (0.08 * (x_hi - x_lo) + 2.0, 0.08 * (y_hi - y_lo) + 2.0);
        let clamp_x = |t: f64| (t.round() as i64).clamp(0, w - 1);
        let clamp_y = |t: f64| (t.round() as i64).clamp(0, h - 1);
        let (xa, xb) =
            (clamp_x((x_lo - mx).max(uv.x - reach_px - 2.0)), clamp_x((x_hi + mx).min(uv.x + reach_px + 2.0)));
        let (ya, yb) =
            (clamp_y((y_lo - my).max(uv.y - reach_px - 2.0)), clamp_y((y_hi + my).min(uv.y + reach_px + 2.0)));
        for y in ya..=yb {
            for x in xa..=xb {
                let k = self.cloud.index[(y * w + x) as usize];
                if k == u32::MAX {
                    continue;
                }
                let q = self.cloud.target[k as usize].2;
                let d = q - c;
                if d.dot(&n).abs() > p.support_band_m {
                    continue;
                }
                let (du, dv) = (d.dot(&u), d.dot(&v));
                let rr = du * du + dv * dv;
                if rr > reach * reach {
                    continue;
                }
                if rr <= r * r {
                    disc.push(q);
                }
                // The pixel covers about ±half_px around its point: mark
                // every cell that square overlaps, so the mask's boundary
                // pixels (centres half a pixel inside the true edge) do not
                // shrink the support.
                let span = |t: f64| {
                    let lo = ((t - half_px - 0.5 * cell) / cell).ceil() as i64;
                    let hi = ((t + half_px + 0.5 * cell) / cell).floor() as i64;
                    (lo + cells, hi + cells)
                };
                let ((u0, u1), (v0, v1)) = (span(du), span(dv));
                for iv in v0.max(0)..=v1.min(side as i64 - 1) {
                    for iu in u0.max(0)..=u1.min(side as i64 - 1) {
                        hit[iv as usize * side + iu as usize] = true;
                    }
                }
            }
        }
        let mut total = 0usize;
        let mut covered = 0usize;
        let depth = self.input.depth.as_slice();
        let missing_supports = |du: f64, dv: f64| {
            let Some(px) = cam.project(&(camera_from_container * (c + u * du + v * dv))) else { return false };
            let (x, y) = (px.x.round() as i64, px.y.round() as i64);
            if x < 0 || y < 0 || x >= w || y >= h {
                return false;
            }
            let i = (y * w + x) as usize;
            self.mask[i] && depth[i] <= 0.0
        };
        for iv in 0..side {
            for iu in 0..side {
                let (du, dv) = ((iu as f64 - cells as f64) * cell, (iv as f64 - cells as f64) * cell);
                if du * du + dv * dv <= r * r {
                    total += 1;
                    let hit = hit[iv * side + iu] || (p.missing_depth_supports && missing_supports(du, dv));
                    covered += hit as usize;
                }
            }
        }
        (covered as f64 / total.max(1) as f64, plane_rms(&disc))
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
        let r = self.params.cup_radius_m;
        let cam = self.input.intrinsics;
        let camera_from_container = self.container_from_camera.inverse();
        let c_cam = camera_from_container * c;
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
                let k = self.cloud.index[(y * w + x) as usize];
                if k == u32::MAX {
                    continue;
                }
                let q = self.cloud.target[k as usize].2;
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
        let mean = pts.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n;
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

/// RMS distance of points from their least-squares plane (0 for < 3 points).
fn plane_rms(pts: &[Point3<f64>]) -> f64 {
    PlaneFit::of(pts).map_or(0.0, |f| f.rms)
}
