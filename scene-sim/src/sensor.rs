//! Depth sensor models: dual Intel SR300 (structured light), Kinect v2
//! (time of flight), and the ideal sensor. Every parameter is in
//! [`SensorParams`]; [`SensorParams::ideal`] turns all effects off.

use crate::objects::Material;

/// SR300 structured-light depth effects.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Sr300Params {
    /// Minimum range, m.
    pub min_range_m: f32,
    /// Maximum range, m.
    pub max_range_m: f32,
    /// Noise σ = `noise_base_m + noise_quadratic_per_m · z²`.
    pub noise_base_m: f32,
    /// Quadratic noise coefficient, 1/m.
    pub noise_quadratic_per_m: f32,
    /// Surfaces seen at more than this angle from the view ray give no depth, degrees.
    pub grazing_max_deg: f32,
    /// Probability of a hole on black (IR-absorbing) material.
    pub black_hole_probability: f32,
    /// Probability of a hole on transparent material.
    pub transparent_hole_probability: f32,
    /// Probability of a hole on metal (and always near the specular direction).
    pub metal_hole_probability: f32,
    /// `cos` of the angle to the view ray above which glossy surfaces saturate (holes).
    pub specular_cos: f32,
    /// The systematic wall artefact: fraction of the image width, on the
    /// left side of each unit's own image, where steep surfaces are corrupted.
    pub wall_artifact_side_fraction: f32,
    /// Incidence angle above which the wall artefact appears, degrees.
    pub wall_artifact_min_angle_deg: f32,
    /// Depth error added by the wall artefact at 90° incidence, m (scaled by
    /// how far the angle exceeds the threshold).
    pub wall_artifact_bias_m: f32,
}

/// Kinect v2 time-of-flight effects.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct KinectParams {
    /// Minimum range, m.
    pub min_range_m: f32,
    /// Maximum range, m.
    pub max_range_m: f32,
    /// Noise σ = base + linear · z.
    pub noise_base_m: f32,
    /// Linear noise coefficient.
    pub noise_linear: f32,
    /// Depth jump between neighbours that produces flying pixels, m.
    pub flying_pixel_jump_m: f32,
    /// Multipath bias in concave corners, m (added where the neighbourhood
    /// is concave).
    pub multipath_bias_m: f32,
    /// Probability of a hole on black material (ToF sees most of it).
    pub black_hole_probability: f32,
}

/// All sensor-model parameters.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SensorParams {
    /// SR300 model.
    pub sr300: Sr300Params,
    /// Kinect v2 model.
    pub kinect: KinectParams,
    /// When true, depth is exact (no noise, holes or artefacts).
    pub ideal: bool,
}

impl Default for SensorParams {
    fn default() -> Self {
        SensorParams {
            sr300: Sr300Params {
                min_range_m: 0.2,
                max_range_m: 1.5,
                noise_base_m: 0.0005,
                noise_quadratic_per_m: 0.0035,
                grazing_max_deg: 78.0,
                black_hole_probability: 0.9,
                transparent_hole_probability: 0.85,
                metal_hole_probability: 0.35,
                specular_cos: 0.995,
                wall_artifact_side_fraction: 0.35,
                wall_artifact_min_angle_deg: 55.0,
                wall_artifact_bias_m: 0.06,
            },
            kinect: KinectParams {
                min_range_m: 0.5,
                max_range_m: 4.5,
                noise_base_m: 0.0015,
                noise_linear: 0.0015,
                flying_pixel_jump_m: 0.05,
                multipath_bias_m: 0.01,
                black_hole_probability: 0.3,
            },
            ideal: false,
        }
    }
}

impl SensorParams {
    /// Exact depth: no noise, holes, artefacts (ranges still apply? no —
    /// everything the renderer sees is returned).
    pub fn ideal() -> Self {
        SensorParams { ideal: true, ..Default::default() }
    }
}

/// Deterministic per-pixel random numbers from a hash of (seed, pixel, salt).
pub(crate) fn hash_uniform(seed: u64, i: usize, salt: u64) -> f32 {
    let mut z = seed ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ salt.wrapping_mul(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 40) as f32 / (1u64 << 24) as f32
}

pub(crate) fn hash_normal(seed: u64, i: usize) -> f32 {
    let u1 = hash_uniform(seed, i, 1).max(1e-7);
    let u2 = hash_uniform(seed, i, 2);
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}

/// Per-pixel inputs of a depth model.
pub(crate) struct PixelSample {
    pub z: f32,
    pub material: Option<Material>,
    /// Cosine between the surface normal and the ray back to the camera.
    pub cos_incidence: f32,
    pub x: usize,
    pub width: usize,
}

/// SR300 depth of one pixel (0 = hole).
pub(crate) fn sr300_pixel(p: &Sr300Params, s: &PixelSample, seed: u64, i: usize) -> f32 {
    if s.z <= 0.0 || s.z < p.min_range_m || s.z > p.max_range_m {
        return 0.0;
    }
    let angle = s.cos_incidence.clamp(-1.0, 1.0).acos().to_degrees();
    if angle > p.grazing_max_deg {
        return 0.0;
    }
    let u = hash_uniform(seed, i, 7);
    match s.material {
        Some(Material::Black) if u < p.black_hole_probability => return 0.0,
        Some(Material::Transparent) if u < p.transparent_hole_probability => return 0.0,
        Some(Material::Metallic) if u < p.metal_hole_probability || s.cos_incidence > p.specular_cos - 0.02 => {
            return 0.0;
        }
        Some(Material::Glossy) if s.cos_incidence > p.specular_cos => return 0.0,
        _ => {}
    }
    let mut z = s.z;
    if (s.x as f32) < p.wall_artifact_side_fraction * s.width as f32 && angle > p.wall_artifact_min_angle_deg {
        let t = (angle - p.wall_artifact_min_angle_deg) / (90.0 - p.wall_artifact_min_angle_deg);
        z += p.wall_artifact_bias_m * t * (0.7 + 0.6 * hash_uniform(seed, i, 9));
    }
    let sigma = p.noise_base_m + p.noise_quadratic_per_m * z * z;
    z + sigma * hash_normal(seed, i)
}

/// Kinect v2 depth of one pixel before the neighbourhood effects.
pub(crate) fn kinect_pixel(p: &KinectParams, s: &PixelSample, seed: u64, i: usize) -> f32 {
    if s.z <= 0.0 || s.z < p.min_range_m || s.z > p.max_range_m {
        return 0.0;
    }
    if matches!(s.material, Some(Material::Black)) && hash_uniform(seed, i, 7) < p.black_hole_probability {
        return 0.0;
    }
    s.z + (p.noise_base_m + p.noise_linear * s.z) * hash_normal(seed, i)
}

/// Kinect flying pixels and multipath on an exact depth image (in place):
/// pixels next to a jump become a blend of both sides; concave
/// neighbourhoods (depth above the mean of opposite neighbours) get a bias.
pub(crate) fn kinect_neighbourhood(p: &KinectParams, exact: &[f32], out: &mut [f32], w: usize, h: usize, seed: u64) {
    for y in 1..h.saturating_sub(1) {
        for x in 1..w - 1 {
            let i = y * w + x;
            if out[i] <= 0.0 {
                continue;
            }
            let (l, r, u, d) = (exact[i - 1], exact[i + 1], exact[i - w], exact[i + w]);
            let z = exact[i];
            let jump = [l, r, u, d].iter().any(|&n| n > 0.0 && (n - z).abs() > p.flying_pixel_jump_m);
            if jump {
                let far = [l, r, u, d].iter().copied().filter(|&n| n > 0.0).fold(z, f32::max);
                let t = hash_uniform(seed, i, 11);
                out[i] = z + t * (far - z);
            } else if l > 0.0 && r > 0.0 && u > 0.0 && d > 0.0 {
                let concave = z - 0.25 * (l + r + u + d);
                if concave > 0.0005 {
                    out[i] += p.multipath_bias_m;
                }
            }
        }
    }
}
