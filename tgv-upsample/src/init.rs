//! Push-pull (pyramid) fill of sparse weighted data: a fast, smooth
//! initialisation for any weight mask.

use crate::plane::Plane;

/// Fills every pixel from the weighted data by averaging down a 2× pyramid
/// until every cell has support, then interpolating back up (bilinear)
/// into the cells without data. Pixels with data keep a weighted blend of
/// their own value and the coarser estimate (weight ≥ 1 keeps them exact).
pub fn push_pull_fill(data: &Plane, weight: &Plane) -> Plane {
    let (w, h) = data.size();
    let mut levels: Vec<(usize, usize, Vec<f32>, Vec<f32>)> = Vec::new();
    let vw: Vec<f32> = data.as_slice().iter().zip(weight.as_slice()).map(|(d, k)| d * k.max(0.0)).collect();
    let ww: Vec<f32> = weight.as_slice().iter().map(|k| k.max(0.0)).collect();
    levels.push((w, h, vw, ww));
    // Push: 2×2 sums.
    loop {
        let (lw, lh, v, k) = levels.last().expect("at least one level");
        if (*lw == 1 && *lh == 1) || k.iter().all(|&x| x > 0.0) {
            break;
        }
        let (nw, nh) = (lw.div_ceil(2), lh.div_ceil(2));
        let mut nv = vec![0.0f32; nw * nh];
        let mut nk = vec![0.0f32; nw * nh];
        for y in 0..*lh {
            for x in 0..*lw {
                let j = (y / 2) * nw + x / 2;
                nv[j] += v[y * lw + x];
                nk[j] += k[y * lw + x];
            }
        }
        // Normalise the weight so one sample keeps weight ≤ 1 per level.
        for j in 0..nw * nh {
            if nk[j] > 1.0 {
                nv[j] /= nk[j];
                nk[j] = 1.0;
            } else if nk[j] > 0.0 {
                // value stays a weighted sum with total weight nk.
            }
        }
        levels.push((nw, nh, nv, nk));
    }
    // Pull: from the coarsest level down.
    let (cw, ch, cv, ck) = levels.pop().expect("coarsest level");
    let mut est: Vec<f32> = cv.iter().zip(&ck).map(|(v, k)| if *k > 0.0 { v / k } else { 0.0 }).collect();
    let (mut ew, mut eh) = (cw, ch);
    while let Some((lw, lh, v, k)) = levels.pop() {
        let mut next = vec![0.0f32; lw * lh];
        for y in 0..lh {
            for x in 0..lw {
                // Bilinear sample of the coarse estimate at this pixel's centre.
                let fx = ((x as f32 + 0.5) / 2.0 - 0.5).clamp(0.0, (ew - 1) as f32);
                let fy = ((y as f32 + 0.5) / 2.0 - 0.5).clamp(0.0, (eh - 1) as f32);
                let (x0, y0) = (fx.floor() as usize, fy.floor() as usize);
                let (x1, y1) = ((x0 + 1).min(ew - 1), (y0 + 1).min(eh - 1));
                let (tx, ty) = (fx - x0 as f32, fy - y0 as f32);
                let top = est[y0 * ew + x0] * (1.0 - tx) + est[y0 * ew + x1] * tx;
                let bot = est[y1 * ew + x0] * (1.0 - tx) + est[y1 * ew + x1] * tx;
                let coarse = top * (1.0 - ty) + bot * ty;
                let i = y * lw + x;
                let kk = k[i].min(1.0);
                let own = if k[i] > 0.0 { v[i] / k[i] } else { 0.0 };
                next[i] = kk * own + (1.0 - kk) * coarse;
            }
        }
        est = next;
        (ew, eh) = (lw, lh);
    }
    Plane::new(w, h, est).expect("same size as the input")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fills_constant_and_keeps_data() {
        let data = Plane::from_fn(37, 23, |_, _| 0.7);
        let weight = Plane::from_fn(37, 23, |x, y| if (x * 7 + y * 3) % 11 == 0 { 1.0 } else { 0.0 });
        let out = push_pull_fill(&data, &weight);
        assert!(out.as_slice().iter().all(|v| (v - 0.7).abs() < 1e-6));
        let ramp = Plane::from_fn(37, 23, |x, _| x as f32);
        let out = push_pull_fill(&ramp, &weight);
        for (i, (o, k)) in out.as_slice().iter().zip(weight.as_slice()).enumerate() {
            if *k > 0.0 {
                assert!((o - ramp.as_slice()[i]).abs() < 1e-5);
            }
        }
    }
}
