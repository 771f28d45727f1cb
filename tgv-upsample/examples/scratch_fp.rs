#![allow(missing_docs)]
use tgv_upsample::baselines::{GridPlacement, joint_bilateral_upsample};
use tgv_upsample::{Plane, TgvParams, rmse, tgv_upsample};
#[path = "../tests/support/middlebury.rs"]
mod middlebury;
fn env(k: &str, d: f32) -> f32 {
    std::env::var(k).ok().and_then(|v| v.parse().ok()).unwrap_or(d)
}
fn main() {
    let dir = std::path::PathBuf::from(std::env::args().nth(1).unwrap());
    let scene = middlebury::load_scene(&dir, env("GS", 1.0)).unwrap();
    let (w, h) = scene.gt.size();
    for (factor, low) in &scene.inputs {
        let pl = GridPlacement::ferstl(*factor).unwrap();
        let (d, wt) = pl.scatter(low, w, h);
        let s = *factor as f32;
        let t = std::time::Instant::now();
        let (jd, jc) =
            joint_bilateral_upsample(&d, &wt, &scene.guide, *factor, s * env("SS", 0.5), env("SR", 0.05)).unwrap();
        let jb = rmse(&jd, &scene.gt).unwrap();
        let mx = jc.as_slice().iter().cloned().fold(0.0f32, f32::max);
        let kap = env("KAP", 1.0);
        let wt2 = Plane::from_fn(w, h, |x, y| {
            let c = jc.at(x, y) / mx;
            let base = kap * c.min(1.0);
            if wt.at(x, y) > 0.0 { 1.0f32.max(base) } else { base }
        });
        let d2 = Plane::from_fn(w, h, |x, y| if wt.at(x, y) > 0.0 { d.at(x, y) } else { jd.at(x, y) });
        let params = TgvParams {
            lambda: env("LAM", 40.0),
            alpha0: env("A0", 17.0),
            alpha1: env("A1", 1.2),
            step_update: env("SU", 1.0) > 0.5,
            max_iterations: env("IT", 1000.0) as usize,
            pyramid_levels: env("PL", 3.0) as usize,
            ..Default::default()
        };
        let (out, rep) = tgv_upsample(&d2, &wt2, &scene.guide, &params).unwrap();
        println!(
            "x{factor} jbu {jb:.3} tgv_fp {:.3} its {} ms {:.0}",
            rmse(&out, &scene.gt).unwrap(),
            rep.iterations,
            t.elapsed().as_secs_f64() * 1e3
        );
    }
}
