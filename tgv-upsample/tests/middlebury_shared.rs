//! Checks on the noisy Middlebury scenes in `../shared/data/ferstl-middlebury`
//! (`$CLUTTER_SHARED_DATA` overrides the data folder).

mod support;

use std::path::PathBuf;

use support::middlebury::{load_scene, scene_dirs};
use tgv_upsample::baselines::{GridPlacement, bicubic_upsample};
use tgv_upsample::{TgvParams, rmse, tgv_upsample, tgv_upsample_multichannel};

fn data_dir() -> Option<PathBuf> {
    let base = std::env::var_os("CLUTTER_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"));
    let dir = base.join("ferstl-middlebury");
    if dir.is_dir() {
        return Some(dir);
    }
    assert!(std::env::var_os("CI").is_none(), "shared data missing at {} under CI", dir.display());
    eprintln!("SKIPPED: shared data not found at {} (set CLUTTER_SHARED_DATA)", dir.display());
    None
}

/// Bicubic RMSEs from the data set's README (×2, ×4, ×8, ×16).
const REFERENCE: [(&str, [f64; 4]); 3] =
    [("art", [5.33, 6.08, 7.29, 9.60]), ("books", [5.00, 5.16, 5.46, 5.98]), ("moebius", [5.34, 5.51, 5.68, 6.11])];

#[test]
fn bicubic_reproduces_the_reference_rmse() {
    let Some(dir) = data_dir() else { return };
    let mut checked = 0;
    for scene_dir in scene_dirs(&dir).unwrap() {
        let s = load_scene(&scene_dir, 1.0).unwrap();
        let Some((_, refs)) = REFERENCE.iter().find(|(n, _)| *n == s.name) else { continue };
        let (w, h) = s.gt.size();
        for (factor, low) in &s.inputs {
            let out = bicubic_upsample(low, GridPlacement::pixel_centres(*factor).unwrap(), w, h).unwrap();
            let e = rmse(&out, &s.gt).unwrap();
            let expected = refs[factor.trailing_zeros() as usize - 1];
            assert!((e - expected).abs() <= 0.05, "{} x{factor}: {e:.3} vs {expected}", s.name);
            checked += 1;
        }
    }
    assert_eq!(checked, 12);
}

#[test]
fn tgv_beats_bicubic_by_a_quarter_on_moebius_x4() {
    let Some(dir) = data_dir() else { return };
    let s = load_scene(&dir.join("moebius"), 1.0).unwrap();
    let (w, h) = s.gt.size();
    let (factor, low) = s.inputs.iter().find(|(f, _)| *f == 4).unwrap();
    let (d, wt) = GridPlacement::ferstl(*factor).unwrap().scatter(low, w, h);
    let (out, _) = tgv_upsample(&d, &wt, &s.guide, &TgvParams::default()).unwrap();
    let tgv = rmse(&out, &s.gt).unwrap();
    let bicubic = rmse(&bicubic_upsample(low, GridPlacement::pixel_centres(4).unwrap(), w, h).unwrap(), &s.gt).unwrap();
    assert!(tgv <= 0.75 * bicubic, "tgv {tgv:.3} vs bicubic {bicubic:.3}");
}

#[test]
fn colour_guided_sparse_preset_beats_bicubic_by_a_quarter_on_art_x8() {
    // art ×8 is the hardest case that meets the goal: the grey guide with
    // the default parameters gives 0.81 × bicubic here.
    let Some(dir) = data_dir() else { return };
    let s = load_scene(&dir.join("art"), 1.0).unwrap();
    let (w, h) = s.gt.size();
    let (factor, low) = s.inputs.iter().find(|(f, _)| *f == 8).unwrap();
    let (d, wt) = GridPlacement::ferstl(*factor).unwrap().scatter(low, w, h);
    let params = TgvParams::for_grid_factor(*factor);
    let (out, _) = tgv_upsample_multichannel(&d, &wt, &s.guide_rgb, &params).unwrap();
    let tgv = rmse(&out, &s.gt).unwrap();
    let bicubic = rmse(&bicubic_upsample(low, GridPlacement::pixel_centres(8).unwrap(), w, h).unwrap(), &s.gt).unwrap();
    assert!(tgv <= 0.75 * bicubic, "tgv {tgv:.3} vs bicubic {bicubic:.3}");
}
