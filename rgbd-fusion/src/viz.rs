//! False-colour renderings for looking at depth maps.

use crate::image::{DepthImage, RgbImage};

/// Control points of a perceptually ordered blue → cyan → green → yellow →
/// red ramp (linear interpolation between them).
const RAMP: [[f32; 3]; 6] = [
    [48.0, 18.0, 59.0],
    [40.0, 120.0, 240.0],
    [30.0, 210.0, 190.0],
    [140.0, 240.0, 60.0],
    [250.0, 180.0, 40.0],
    [180.0, 20.0, 10.0],
];

/// Colour of `t` in `[0, 1]` on the ramp (clamped).
pub fn ramp_color(t: f32) -> [u8; 3] {
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let x = t * (RAMP.len() - 1) as f32;
    let i = (x.floor() as usize).min(RAMP.len() - 2);
    let f = x - i as f32;
    let (a, b) = (RAMP[i], RAMP[i + 1]);
    [0, 1, 2].map(|c| (a[c] + f * (b[c] - a[c])).round() as u8)
}

/// Colour-maps depth between `near_m` (blue) and `far_m` (red); missing
/// depth is black.
pub fn colorize_depth(depth: &DepthImage, near_m: f32, far_m: f32) -> RgbImage {
    let span = (far_m - near_m).max(1e-6);
    let data = depth
        .as_slice()
        .iter()
        .flat_map(|&z| if z > 0.0 { ramp_color((z - near_m) / span) } else { [0, 0, 0] })
        .collect();
    RgbImage::from_vec(depth.width(), depth.height(), data).expect("3 bytes per depth pixel")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_ends_and_missing_depth() {
        assert_eq!(ramp_color(0.0), [48, 18, 59]);
        assert_eq!(ramp_color(1.0), [180, 20, 10]);
        assert_eq!(ramp_color(f32::NAN), ramp_color(0.0));
        let d = DepthImage::from_vec(2, 1, vec![0.0, 1.0]).unwrap();
        let c = colorize_depth(&d, 0.5, 1.0);
        assert_eq!(c.pixel(0, 0), Some([0, 0, 0]));
        assert_eq!(c.pixel(1, 0), Some([180, 20, 10]));
    }
}
