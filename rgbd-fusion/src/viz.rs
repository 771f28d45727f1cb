//! False-colour renderings for looking at depth maps, and box outlines for looking at detections.

use crate::image::{ClassMap, DepthImage, RgbImage};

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

/// A distinct colour per class `k` ≥ 1 (steps around the ramp, so
/// neighbouring ids differ); class 0 (background) is black.
pub fn label_color(k: u16) -> [u8; 3] {
    if k == 0 {
        return [0, 0, 0];
    }
    // 0.618… (golden ratio) steps spread any number of ids over the ramp.
    ramp_color(((f32::from(k) * 0.618_034) % 1.0) * 0.9 + 0.05)
}

/// `rgb` with `labels` blended in: labelled pixels take ⅔ of their class's
/// [`label_color`], background is dimmed to half.
///
/// # Panics
/// Never; pixels outside `labels` stay as they are.
pub fn overlay_labels(rgb: &RgbImage, labels: &ClassMap) -> RgbImage {
    let mut out = rgb.clone();
    for y in 0..rgb.height() {
        for x in 0..rgb.width() {
            let (Some(c), Some(k)) = (rgb.pixel(x, y), labels.get(x, y)) else { continue };
            let px = if k == 0 {
                c.map(|v| v / 2)
            } else {
                let m = label_color(k);
                [0, 1, 2].map(|i| ((u16::from(c[i]) + 2 * u16::from(m[i])) / 3) as u8)
            };
            out.put_pixel(x, y, px);
        }
    }
    out
}

/// A filled disc of `radius` pixels at `(cx, cy)`; parts outside are skipped.
pub fn draw_disc(img: &mut RgbImage, (cx, cy): (f64, f64), radius: f64, rgb: [u8; 3]) {
    let r = radius.max(0.5);
    let (w, h) = (img.width() as i64, img.height() as i64);
    for y in ((cy - r).floor() as i64).max(0)..=((cy + r).ceil() as i64).min(h - 1) {
        for x in ((cx - r).floor() as i64).max(0)..=((cx + r).ceil() as i64).min(w - 1) {
            if (x as f64 - cx).powi(2) + (y as f64 - cy).powi(2) <= r * r {
                img.put_pixel(x as u32, y as u32, rgb);
            }
        }
    }
}

/// A line `thickness` pixels wide from `a` to `b`; parts outside are skipped.
pub fn draw_line(img: &mut RgbImage, a: (f64, f64), b: (f64, f64), thickness: f64, rgb: [u8; 3]) {
    if ![a.0, a.1, b.0, b.1].iter().all(|v| v.is_finite()) {
        return;
    }
    let steps = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).clamp(1, 100_000);
    for i in 0..=steps {
        let t = i as f64 / steps as f64;
        draw_disc(img, (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)), 0.5 * thickness, rgb);
    }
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

    #[test]
    fn overlays_and_marks() {
        let rgb = RgbImage::from_vec(3, 1, vec![200; 9]).unwrap();
        let labels = ClassMap::new(3, 1, vec![0, 1, 2]).unwrap();
        let o = overlay_labels(&rgb, &labels);
        assert_eq!(o.pixel(0, 0), Some([100, 100, 100]));
        assert_ne!(o.pixel(1, 0), o.pixel(2, 0));
        assert_ne!(label_color(1), label_color(2));
        let mut img = RgbImage::new_black(9, 9);
        draw_disc(&mut img, (4.0, 4.0), 2.0, [255, 0, 0]);
        assert_eq!(img.pixel(4, 6), Some([255, 0, 0]));
        assert_eq!(img.pixel(6, 6), Some([0, 0, 0]));
        draw_line(&mut img, (0.0, 0.0), (8.0, 0.0), 1.0, [0, 255, 0]);
        assert_eq!(img.pixel(8, 0), Some([0, 255, 0]));
        draw_line(&mut img, (-50.0, 8.0), (50.0, 8.0), 1.0, [0, 0, 255]);
        assert_eq!(img.pixel(0, 8), Some([0, 0, 255]));
    }
}

/// Draws the outline of the box `[x0, y0, x1, y1]` (inclusive pixel
/// columns and rows) into `img`, `thickness` pixels wide inwards; parts
/// outside the image are skipped.
pub fn draw_box_outline(img: &mut RgbImage, bbox: [i64; 4], thickness: u32, rgb: [u8; 3]) {
    let [x0, y0, x1, y1] = bbox;
    let t = thickness.max(1) as i64;
    let mut put = |x: i64, y: i64| {
        if x >= 0 && y >= 0 {
            img.put_pixel(x as u32, y as u32, rgb);
        }
    };
    for k in 0..t {
        for x in x0..=x1 {
            put(x, y0 + k);
            put(x, y1 - k);
        }
        for y in y0..=y1 {
            put(x0 + k, y);
            put(x1 - k, y);
        }
    }
}

#[cfg(test)]
mod box_tests {
    use super::*;

    #[test]
    fn outline_covers_the_border_only() {
        let mut img = RgbImage::new_black(10, 8);
        draw_box_outline(&mut img, [2, 1, 6, 5], 1, [255, 0, 0]);
        assert_eq!(img.pixel(2, 1), Some([255, 0, 0]));
        assert_eq!(img.pixel(6, 5), Some([255, 0, 0]));
        assert_eq!(img.pixel(4, 5), Some([255, 0, 0]));
        assert_eq!(img.pixel(4, 3), Some([0, 0, 0]));
        assert_eq!(img.pixel(7, 3), Some([0, 0, 0]));
        // Partly outside: no panic, the inside part drawn.
        draw_box_outline(&mut img, [-3, -3, 3, 3], 2, [0, 255, 0]);
        assert_eq!(img.pixel(3, 0), Some([0, 255, 0]));
    }
}
