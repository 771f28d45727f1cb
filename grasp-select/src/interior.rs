//! Interior points of the target: where a suction cup disc is most likely
//! to fit (far from the mask boundary and from depth discontinuities).

use crate::pixels::PixelIndex;

/// Chamfer (3-4) distance, in units of ⅓ pixel, of every target pixel to
/// the nearest pixel that is not target or lies across a depth step larger
/// than `step_m` from its neighbour; then up to `k` pixels, most interior
/// first, each at least `spacing_px` from those already picked. Returns
/// pixel indices.
///
/// Pixels with an entry in `index` are the target's; `depth` is the
/// row-major `w × h` image, metres.
pub(crate) fn interior_pixels(
    index: &PixelIndex,
    depth: &[f32],
    w: usize,
    h: usize,
    step_m: f32,
    k: usize,
    spacing_px: usize,
) -> Vec<usize> {
    if k == 0 {
        return Vec::new();
    }
    let Some((x0, y0, x1, y1)) = index.bbox() else { return Vec::new() };
    // Work in the bounding box plus a one-pixel border of "outside".
    let (bw, bh) = (x1 - x0 + 3, y1 - y0 + 3);
    const FAR: u32 = u32::MAX / 2;
    let mut d = vec![0u32; bw * bh];
    for by in 1..bh - 1 {
        for bx in 1..bw - 1 {
            let (x, y) = (x0 + bx - 1, y0 + by - 1);
            let i = y * w + x;
            let (xi, yi) = (x as i64, y as i64);
            if index.get(xi, yi) == PixelIndex::NONE {
                continue;
            }
            let z = depth[i];
            // A depth step to a 4-neighbour makes this pixel a boundary.
            let step = |dx: i64, dy: i64| {
                let j = (i as i64 + dy * w as i64 + dx) as usize;
                index.get(xi + dx, yi + dy) != PixelIndex::NONE && (depth[j] - z).abs() > step_m
            };
            let on_step = (x > 0 && step(-1, 0))
                || (x + 1 < w && step(1, 0))
                || (y > 0 && step(0, -1))
                || (y + 1 < h && step(0, 1));
            if !on_step {
                d[by * bw + bx] = FAR;
            }
        }
    }
    // Forward and backward passes.
    for by in 1..bh - 1 {
        for bx in 1..bw - 1 {
            let i = by * bw + bx;
            if d[i] == 0 {
                continue;
            }
            let m = (d[i - 1] + 3).min(d[i - bw] + 3).min(d[i - bw - 1] + 4).min(d[i - bw + 1] + 4);
            d[i] = d[i].min(m);
        }
    }
    for by in (1..bh - 1).rev() {
        for bx in (1..bw - 1).rev() {
            let i = by * bw + bx;
            if d[i] == 0 {
                continue;
            }
            let m = (d[i + 1] + 3).min(d[i + bw] + 3).min(d[i + bw + 1] + 4).min(d[i + bw - 1] + 4);
            d[i] = d[i].min(m);
        }
    }
    // Bucket the interior pixels by distance, most interior first.
    let max = d.iter().copied().max().unwrap_or(0) as usize;
    if max == 0 {
        return Vec::new();
    }
    let mut buckets: Vec<Vec<usize>> = vec![Vec::new(); max + 1];
    for (i, &v) in d.iter().enumerate() {
        if v > 0 {
            buckets[v as usize].push(i);
        }
    }
    let mut picked: Vec<(usize, usize)> = Vec::with_capacity(k);
    let s2 = spacing_px * spacing_px;
    'outer: for bucket in buckets.iter().rev() {
        for &i in bucket {
            let (bx, by) = (i % bw, i / bw);
            if picked.iter().all(|&(px, py)| (px.abs_diff(bx)).pow(2) + (py.abs_diff(by)).pow(2) >= s2) {
                picked.push((bx, by));
                if picked.len() >= k {
                    break 'outer;
                }
            }
        }
    }
    picked.into_iter().map(|(bx, by)| (y0 + by - 1) * w + x0 + bx - 1).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picks_the_centre_of_a_square_and_respects_depth_steps() {
        let (w, h) = (40, 30);
        // A 20 × 20 square at (10..30, 5..25) whose left quarter is 5 cm
        // nearer: its centre is in the right part's middle, not at x = 20.
        let mut index = PixelIndex::new(10, 5, 29, 24);
        let mut depth = vec![0.0f32; w * h];
        for y in 5..25 {
            for x in 10..30 {
                index.set(x, y, 0);
                depth[y * w + x] = if x < 15 { 0.95 } else { 1.0 };
            }
        }
        let p = interior_pixels(&index, &depth, w, h, 0.01, 1, 1);
        assert_eq!(p.len(), 1);
        let (x, y) = (p[0] % w, p[0] / w);
        // The right part is 15 wide and 20 tall: its interior maximum is a
        // vertical run of ties at x ≈ 22.
        assert!((21..=23).contains(&x) && (11..=18).contains(&y), "picked ({x}, {y})");
        // Spacing: a second pick is at least 6 px from the first.
        let p = interior_pixels(&index, &depth, w, h, 0.01, 2, 6);
        let d2 = (p[0] % w).abs_diff(p[1] % w).pow(2) + (p[0] / w).abs_diff(p[1] / w).pow(2);
        assert!(d2 >= 36);
        assert!(interior_pixels(&PixelIndex::new(1, 1, 0, 0), &depth, w, h, 0.01, 3, 1).is_empty());
    }
}
