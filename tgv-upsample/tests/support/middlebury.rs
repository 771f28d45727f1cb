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

fn read_png(path: &Path) -> Result<(usize, usize, usize, Vec<u8>), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut dec = png::Decoder::new(std::io::Cursor::new(bytes));
    dec.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut r = dec.read_info().map_err(|e| e.to_string())?;
    let mut buf = vec![0; r.output_buffer_size().ok_or("png too large")?];
    let info = r.next_frame(&mut buf).map_err(|e| e.to_string())?;
    buf.truncate(info.buffer_size());
    Ok((info.width as usize, info.height as usize, info.color_type.samples(), buf))
}

fn grey(ch: usize, p: &[u8]) -> f32 {
    if ch >= 3 { rgbd_fusion::luma_bt601([p[0], p[1], p[2]]) / 255.0 } else { p[0] as f32 / 255.0 }
}

/// An 8-bit single-channel PNG in its own units (0–255).
pub fn read_gray(path: &Path) -> Result<Plane, String> {
    let (w, h, ch, buf) = read_png(path)?;
    Plane::new(w, h, buf.chunks_exact(ch).map(|p| p[0] as f32).collect()).map_err(|e| e.to_string())
}

/// Loads a scene folder (`gt.png`, `view1.png`, `depth_K_n.png`).
pub fn load_scene(dir: &Path, guide_scale: f32) -> Result<Scene, String> {
    let gt = read_gray(&dir.join("gt.png"))?;
    let (w, h) = gt.size();
    let (gw, gh, ch, rgb) = read_png(&dir.join("view1.png"))?;
    if gw < w || gh < h {
        return Err(format!("{}: guide smaller than gt", dir.display()));
    }
    let (ox, oy) = ((gw - w) / 2, (gh - h) / 2);
    let guide = Plane::from_fn(w, h, |x, y| guide_scale * grey(ch, &rgb[((y + oy) * gw + x + ox) * ch..]));
    let guide_rgb = (0..3)
        .map(|c| {
            let c = if ch >= 3 { c } else { 0 };
            Plane::from_fn(w, h, |x, y| guide_scale * rgb[((y + oy) * gw + x + ox) * ch + c] as f32 / 255.0)
        })
        .collect();
    let mut inputs = Vec::new();
    for k in 1..=4 {
        let p = dir.join(format!("depth_{k}_n.png"));
        if p.is_file() {
            inputs.push((1usize << k, read_gray(&p)?));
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
