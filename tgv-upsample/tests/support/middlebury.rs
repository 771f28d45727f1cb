//! Loader for the noisy Middlebury upsampling scenes (shared by the
//! `middlebury` example and the tests).

#![allow(dead_code)]

use std::path::{Path, PathBuf};

use tgv_upsample::Plane;

/// One scene: ground truth, grey guide (cropped to the ground truth) and
/// the low-resolution inputs present, as `(factor, plane)`.
pub struct Scene {
    /// Folder name.
    pub name: String,
    /// Ground-truth disparity.
    pub gt: Plane,
    /// Grey guide in [0, 1].
    pub guide: Plane,
    /// R, G, B guide planes in [0, 1] (the grey plane three times for a
    /// grey `view1.png`).
    pub guide_rgb: Vec<Plane>,
    /// Low-resolution noisy inputs by factor.
    pub inputs: Vec<(usize, Plane)>,
}

/// An 8-bit single-channel PNG in its own units (0–255).
pub fn read_gray(path: &Path) -> Result<Plane, String> {
    let img = rgbd_fusion::io::read_gray8_png(path).map_err(|e| e.to_string())?;
    Plane::new(img.width as usize, img.height as usize, img.data.iter().map(|&v| v as f32).collect())
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// Loads a scene folder (`gt.png`, `view1.png`, `depth_K_n.png`).
pub fn load_scene(dir: &Path, guide_scale: f32) -> Result<Scene, String> {
    let gt = read_gray(&dir.join("gt.png"))?;
    let (w, h) = gt.size();
    // A grey guide is read with its value replicated to three channels.
    let view = dir.join("view1.png");
    let rgb = rgbd_fusion::io::read_rgb(&view).map_err(|e| e.to_string())?;
    let (gw, gh) = (rgb.width() as usize, rgb.height() as usize);
    if gw < w || gh < h {
        return Err(format!("{}: guide smaller than gt", dir.display()));
    }
    let (ox, oy) = ((gw - w) / 2, (gh - h) / 2);
    let at = |x: usize, y: usize| rgb.pixel((x + ox) as u32, (y + oy) as u32).expect("inside the guide");
    let guide = Plane::from_fn(w, h, |x, y| guide_scale * rgbd_fusion::luma_bt601(at(x, y)) / 255.0);
    let guide_rgb = (0..3).map(|c| Plane::from_fn(w, h, |x, y| guide_scale * at(x, y)[c] as f32 / 255.0)).collect();
    let mut inputs = Vec::new();
    for k in 1..=4 {
        let p = dir.join(format!("depth_{k}_n.png"));
        if p.is_file() {
            let (factor, low) = (1usize << k, read_gray(&p)?);
            // The input must be the ground truth's size divided by its factor
            // (rounded either way): a file of another factor is refused.
            let fits = |n: usize, full: usize| n == full / factor || n == full.div_ceil(factor);
            if !(fits(low.width(), w) && fits(low.height(), h)) {
                return Err(format!(
                    "{}: {} × {} is not the {w} × {h} ground truth divided by {factor}",
                    p.display(),
                    low.width(),
                    low.height()
                ));
            }
            inputs.push((factor, low));
        }
    }
    let name = dir.file_name().and_then(|n| n.to_str()).unwrap_or("?").to_owned();
    Ok(Scene { name, gt, guide, guide_rgb, inputs })
}

/// Scene folders (those with `gt.png`) under `root`, sorted.
pub fn scene_dirs(root: &Path) -> Result<Vec<PathBuf>, String> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(root)
        .map_err(|e| format!("{}: {e}", root.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("gt.png").is_file())
        .collect();
    v.sort();
    Ok(v)
}
