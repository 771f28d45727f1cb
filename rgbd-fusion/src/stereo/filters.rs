//! Post-processing of ELAS disparity maps: left/right check, speckle
//! removal, gap interpolation, adaptive mean and median filtering.
//! Invalid pixels hold [`NONE`] throughout.

use rayon::prelude::*;

use super::ElasParams;
use super::dense::{Dense, NONE};
use super::descriptor::Descriptors;

#[inline]
fn valid(d: f32) -> bool {
    d >= 0.0
}

/// Keeps left disparities whose right-image match points back within
/// `threshold` pixels.
pub fn left_right_check(left: &mut [f32], right: &[f32], width: usize, threshold: f32) {
    left.par_chunks_mut(width).zip(right.par_chunks(width)).for_each(|(l, r)| {
        for u in 0..width {
            let d = l[u];
            if !valid(d) {
                continue;
            }
            let ur = (u as f32 - d).round();
            if ur < 0.0 || ur >= width as f32 {
                l[u] = NONE;
                continue;
            }
            let dr = r[ur as usize];
            if !valid(dr) || (dr - d).abs() > threshold {
                l[u] = NONE;
            }
        }
    });
}

/// Largest difference between a refined left disparity and the refined right
/// disparity it points at for the refinement to be kept, pixels. Tight on
/// purpose: correct matches of a clean half-pixel plane disagree by up to
/// ≈ 0.2 px, so this gives up some coverage, but a looser one lets more
/// matches that are a pixel off be refined further off (bad1 against
/// whole-pixel ground truth on art × 2 / teddy × 3 over the integer result,
/// measured with the centre-only support cost: +0.06 / +0.10 points at 0.1,
/// +0.15 / +0.21 at 0.15, +0.22 / +0.46 at 0.25).
pub const SUBPIXEL_LR_PX: f32 = 0.1;

/// Half size of the window that must be one surface for a pixel to be
/// refined: 4 covers the 9-pixel windows of [`adaptive_mean`] and of gap
/// filling's and the medians' reach around a pixel.
pub const SUBPIXEL_SURFACE_RADIUS: usize = 4;

/// Per pixel: every matched disparity of the `(2r+1)²` window around it
/// (clipped to the image) is within 1 px of the pixel's own, which is valid
/// (separable min / max filters; unmatched pixels are no evidence).
fn one_surface(disp: &[f32], width: usize, r: usize) -> Vec<bool> {
    let height = disp.len() / width;
    // Row pass: min and max of the valid values in each horizontal window.
    let (mut lo, mut hi) = (vec![0f32; disp.len()], vec![0f32; disp.len()]);
    lo.par_chunks_mut(width).zip(hi.par_chunks_mut(width)).enumerate().for_each(|(v, (lo, hi))| {
        let row = &disp[v * width..(v + 1) * width];
        window_extreme(row.iter().map(|&d| if valid(d) { d } else { f32::INFINITY }), r, lo, (f32::min, f32::INFINITY));
        window_extreme(
            row.iter().map(|&d| if valid(d) { d } else { f32::NEG_INFINITY }),
            r,
            hi,
            (f32::max, f32::NEG_INFINITY),
        );
    });
    // Column pass over the row results.
    let mut out = vec![false; disp.len()];
    out.par_chunks_mut(width).enumerate().for_each(|(v, o)| {
        let (mut l, mut h) = (vec![f32::INFINITY; width], vec![f32::NEG_INFINITY; width]);
        for y in v.saturating_sub(r)..=(v + r).min(height - 1) {
            let (lr, hr) = (&lo[y * width..(y + 1) * width], &hi[y * width..(y + 1) * width]);
            for u in 0..width {
                l[u] = l[u].min(lr[u]);
                h[u] = h[u].max(hr[u]);
            }
        }
        let row = &disp[v * width..(v + 1) * width];
        for u in 0..width {
            let c = row[u];
            o[u] = valid(c) && h[u] - c <= 1.0 && c - l[u] <= 1.0;
        }
    });
    out
}

/// `out[u] = op` over `values[u − r ..= u + r]` (clipped to the row), for
/// an idempotent `op` (min, max) with its `neutral` element: windows of doubling length, then two
/// overlapping ones of the largest power of two that fits (a sparse table).
fn window_extreme(
    values: impl Iterator<Item = f32>,
    r: usize,
    out: &mut [f32],
    (op, neutral): (impl Fn(f32, f32) -> f32, f32),
) {
    let n = out.len();
    // Padded by r neutral values on both sides.
    let mut cur: Vec<f32> =
        std::iter::repeat_n(neutral, r).chain(values).chain(std::iter::repeat_n(neutral, r)).collect();
    let span = 2 * r + 1;
    let mut k = 1;
    while 2 * k <= span {
        for i in 0..cur.len() - k {
            cur[i] = op(cur[i], cur[i + k]);
        }
        k *= 2;
    }
    // cur[i] now covers [i, i + k); the window of u is [u, u + span) padded.
    for u in 0..n {
        out[u] = op(cur[u], cur[u + span - k]);
    }
}

/// Replaces values of the post-processed integer map `d` by the pixel's own
/// match plus its sub-pixel offset ([`Dense::offset`]) where all of these
/// hold:
/// - post-processing kept the match or moved it by at most a pixel (the
///   median choosing between neighbours of one surface);
/// - the matches around it are one surface ([`SUBPIXEL_SURFACE_RADIUS`]):
///   near a discontinuity the matching window straddles two surfaces and its
///   cost curve carries the bias of both;
/// - the refined left disparity agrees within [`SUBPIXEL_LR_PX`] with the
///   refined right disparities it points at (linearly interpolated between
///   the two right pixels around it).
///
/// Filled values and matches that fail a test stay as the integer pipeline
/// made them.
pub fn apply_subpixel(
    d: &mut [f32],
    (left, dl): (&Dense, &Descriptors),
    (right, dr): (&Dense, &Descriptors),
    p: &ElasParams,
) {
    let width = dl.width;
    let smooth = one_surface(&left.disp, width, SUBPIXEL_SURFACE_RADIUS);
    d.par_chunks_mut(width).enumerate().for_each(|(v, row)| {
        let raw = &left.disp[v * width..(v + 1) * width];
        // Refined right disparities of this row, computed on first use.
        let mut right_row: Vec<Option<Option<f32>>> = vec![None; width];
        let mut refined_right = |x: usize| {
            *right_row[x].get_or_insert_with(|| right.offset(dr, dl, x, v, p).map(|o| right.disp[v * width + x] + o))
        };
        for u in 0..width {
            if !valid(row[u]) || !smooth[v * width + u] || (row[u] - raw[u]).abs() > 1.0 {
                continue;
            }
            let Some(o) = left.offset(dl, dr, u, v, p) else { continue };
            let refined = raw[u] + o;
            let x = u as f32 - refined;
            let x0 = x.floor();
            if x0 < 0.0 || x0 as usize + 1 >= width {
                continue;
            }
            let (i0, f) = (x0 as usize, x - x0);
            if let (Some(r0), Some(r1)) = (refined_right(i0), refined_right(i0 + 1))
                && (r0 * (1.0 - f) + r1 * f - refined).abs() <= SUBPIXEL_LR_PX
            {
                row[u] = refined;
            }
        }
    });
}

/// Invalidates 4-connected segments (neighbours within `similarity`) with
/// fewer than `min_size` pixels.
pub fn remove_speckles(d: &mut [f32], width: usize, height: usize, similarity: f32, min_size: usize) {
    if min_size <= 1 {
        return;
    }
    let mut label = vec![0u32; d.len()];
    let mut stack = Vec::new();
    let mut members = Vec::new();
    let mut next = 1u32;
    for start in 0..d.len() {
        if label[start] != 0 || !valid(d[start]) {
            continue;
        }
        label[start] = next;
        stack.push(start);
        members.clear();
        while let Some(i) = stack.pop() {
            members.push(i);
            for j in crate::image::neighbours4(i, width, height) {
                if label[j] == 0 && valid(d[j]) && (d[j] - d[i]).abs() <= similarity {
                    label[j] = next;
                    stack.push(j);
                }
            }
        }
        if members.len() < min_size {
            for &i in &members {
                d[i] = NONE;
            }
        }
        next += 1;
    }
}

/// Fills invalid runs of at most `max_gap` pixels along rows, then columns:
/// with the mean of the two ends if they differ by less than 3 px, else with
/// the smaller (background) one. With `extrapolate_borders`, invalid runs
/// touching the image border are filled with the nearest valid value too.
pub fn interpolate_gaps(d: &mut [f32], width: usize, height: usize, max_gap: usize, extrapolate_borders: bool) {
    if max_gap == 0 {
        return;
    }
    let fill_line = |line: &mut [f32]| {
        let n = line.len();
        let mut last_valid: Option<usize> = None;
        let mut u = 0;
        while u < n {
            if valid(line[u]) {
                if let Some(a) = last_valid {
                    let gap = u - a - 1;
                    if gap > 0 && gap <= max_gap {
                        let (d1, d2) = (line[a], line[u]);
                        let fill = if (d1 - d2).abs() < 3.0 { 0.5 * (d1 + d2) } else { d1.min(d2) };
                        line[a + 1..u].iter_mut().for_each(|x| *x = fill);
                    }
                } else if extrapolate_borders && u > 0 && u <= max_gap {
                    let fill = line[u];
                    line[..u].iter_mut().for_each(|x| *x = fill);
                }
                last_valid = Some(u);
            }
            u += 1;
        }
        if extrapolate_borders
            && let Some(a) = last_valid
            && n - a - 1 <= max_gap
        {
            let fill = line[a];
            line[a + 1..].iter_mut().for_each(|x| *x = fill);
        }
    };
    d.par_chunks_mut(width).for_each(fill_line);
    // Columns: transpose, fill, transpose back.
    let mut t = vec![NONE; d.len()];
    for v in 0..height {
        for u in 0..width {
            t[u * height + v] = d[v * width + u];
        }
    }
    t.par_chunks_mut(height).for_each(fill_line);
    for v in 0..height {
        for u in 0..width {
            d[v * width + u] = t[u * height + v];
        }
    }
}

/// Edge-preserving smoothing: each valid disparity becomes the mean of the
/// valid disparities in a 9-pixel row window, then a 9-pixel column window,
/// weighted by `max(0, 1 − |ΔI| / 16)` on the guide image intensities.
pub fn adaptive_mean(d: &mut [f32], gray: &[u8], width: usize, height: usize) {
    let pass = |d: &[f32], horizontal: bool| -> Vec<f32> {
        let mut out = d.to_vec();
        out.par_chunks_mut(width).enumerate().for_each(|(v, row)| {
            for u in 0..width {
                let i = v * width + u;
                if !valid(d[i]) {
                    continue;
                }
                let (mut s, mut ws) = (0f32, 0f32);
                for k in -4isize..=4 {
                    let (uu, vv) = if horizontal { (u as isize + k, v as isize) } else { (u as isize, v as isize + k) };
                    if uu < 0 || vv < 0 || uu >= width as isize || vv >= height as isize {
                        continue;
                    }
                    let j = vv as usize * width + uu as usize;
                    if !valid(d[j]) {
                        continue;
                    }
                    let w = (1.0 - (gray[j] as f32 - gray[i] as f32).abs() / 16.0).max(0.0);
                    s += w * d[j];
                    ws += w;
                }
                if ws > 0.0 {
                    row[u] = s / ws;
                }
            }
        });
        out
    };
    let h = pass(d, true);
    let v = pass(&h, false);
    d.copy_from_slice(&v);
}

/// 3 × 3 median over the valid disparities of each valid pixel. Windows
/// without invalid pixels take the exact median of nine from sorted columns
/// (the median of the lows' maximum, the middles' median and the highs'
/// minimum), computed for whole rows at once; the others sort their valid
/// values.
pub fn median3(d: &mut [f32], width: usize, height: usize) {
    let src = d.to_vec();
    let (min3, max3) = (|a: f32, b: f32, c: f32| a.min(b).min(c), |a: f32, b: f32, c: f32| a.max(b).max(c));
    let med3 = |a: f32, b: f32, c: f32| a.max(b).min(a.min(b).max(c));
    d.par_chunks_mut(width).enumerate().for_each(|(v, row)| {
        let interior_row = v > 0 && v + 1 < height && width >= 3;
        let (mut lo, mut mid, mut hi, mut bad) =
            (vec![0f32; width], vec![0f32; width], vec![0f32; width], vec![false; width]);
        if interior_row {
            let (a, b, c) = (
                &src[(v - 1) * width..v * width],
                &src[v * width..(v + 1) * width],
                &src[(v + 1) * width..(v + 2) * width],
            );
            for u in 0..width {
                lo[u] = min3(a[u], b[u], c[u]);
                mid[u] = med3(a[u], b[u], c[u]);
                hi[u] = max3(a[u], b[u], c[u]);
                bad[u] = !(valid(a[u]) && valid(b[u]) && valid(c[u]));
            }
        }
        let mut buf = [0f32; 9];
        for u in 0..width {
            if !valid(src[v * width + u]) {
                continue;
            }
            if interior_row && u > 0 && u + 1 < width && !(bad[u - 1] || bad[u] || bad[u + 1]) {
                row[u] = med3(
                    max3(lo[u - 1], lo[u], lo[u + 1]),
                    med3(mid[u - 1], mid[u], mid[u + 1]),
                    min3(hi[u - 1], hi[u], hi[u + 1]),
                );
                continue;
            }
            let mut n = 0;
            for vv in v.saturating_sub(1)..=(v + 1).min(height - 1) {
                for uu in u.saturating_sub(1)..=(u + 1).min(width - 1) {
                    let x = src[vv * width + uu];
                    if valid(x) {
                        buf[n] = x;
                        n += 1;
                    }
                }
            }
            let s = &mut buf[..n];
            let (_, m, _) = s.select_nth_unstable_by(n / 2, f32::total_cmp);
            row[u] = *m;
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_equals_sorting_with_and_without_invalid_pixels() {
        let (w, h) = (23, 17);
        let mut seed = 12345u32;
        let mut d: Vec<f32> = (0..w * h)
            .map(|_| {
                seed = seed.wrapping_mul(1664525).wrapping_add(1013904223);
                if seed >> 28 == 0 { NONE } else { (seed >> 20) as f32 / 16.0 }
            })
            .collect();
        let src = d.clone();
        median3(&mut d, w, h);
        for v in 0..h {
            for u in 0..w {
                let i = v * w + u;
                if src[i] == NONE {
                    assert_eq!(d[i], NONE);
                    continue;
                }
                let mut s: Vec<f32> = (v.saturating_sub(1)..=(v + 1).min(h - 1))
                    .flat_map(|y| (u.saturating_sub(1)..=(u + 1).min(w - 1)).map(move |x| (x, y)))
                    .map(|(x, y)| src[y * w + x])
                    .filter(|x| *x != NONE)
                    .collect();
                s.sort_by(f32::total_cmp);
                assert_eq!(d[i], s[s.len() / 2], "({u}, {v})");
            }
        }
    }

    #[test]
    fn short_gaps_are_filled_long_ones_kept() {
        let mut d = vec![5.0, NONE, NONE, 5.0, NONE, NONE, NONE, NONE, 9.0];
        interpolate_gaps(&mut d, 9, 1, 2, false);
        assert_eq!(d[..4], [5.0, 5.0, 5.0, 5.0]);
        assert!(d[4..8].iter().all(|x| *x == NONE));
        // A discontinuity is filled with the smaller (background) side.
        let mut d = vec![5.0, NONE, 9.0];
        interpolate_gaps(&mut d, 3, 1, 4, false);
        assert_eq!(d[1], 5.0);
    }

    #[test]
    fn small_segments_are_removed() {
        // A 2-pixel island of disparity 20 in a sea of 3.
        let mut d = vec![3.0; 25];
        d[12] = 20.0;
        d[13] = 20.0;
        remove_speckles(&mut d, 5, 5, 1.0, 3);
        assert_eq!((d[12], d[13]), (NONE, NONE));
        assert_eq!(d.iter().filter(|x| **x == 3.0).count(), 23);
    }
}
