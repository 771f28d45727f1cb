//! The demo's report folder: pictures of every stage (PNG), `report.html`
//! (opens in a browser from the folder, no server, no network) and
//! `summary.json`. Both files are written last and atomically, so a failed
//! run never leaves a report that looks complete.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context as _;
use nalgebra::{Isometry3, Point3, Vector3};
use rgbd_fusion::viz::{colorize_depth, draw_box_outline, draw_disc, draw_line, label_color, overlay_labels};
use rgbd_fusion::{CameraIntrinsics, ClassMap, DepthImage, RgbImage};
use seg_net::Detection;

use crate::demo::{DemoSummary, PickRow};
use crate::eval::Figures;

/// Depth range of the false-colour pictures, m.
pub const DEPTH_RANGE_M: (f32, f32) = (0.2, 1.2);

/// Detections below this score are not drawn (pictures, overlays, the rerun recording).
pub const MIN_DETECTION_SCORE: f32 = 0.3;

/// Writes `img` as `dir/name` and returns `name`.
///
/// # Errors
/// I/O errors.
pub fn save(dir: &Path, name: &str, img: &RgbImage) -> anyhow::Result<String> {
    rgbd_fusion::io::write_rgb_png(dir.join(name), img).with_context(|| format!("writing {name}"))?;
    Ok(name.to_owned())
}

/// False-colour depth (blue near, red far, black missing).
pub fn depth_picture(depth: &DepthImage) -> RgbImage {
    colorize_depth(depth, DEPTH_RANGE_M.0, DEPTH_RANGE_M.1)
}

/// Boxes of `dets` (score ≥ `min_score`) in their class colours on `rgb`.
pub fn detections_picture(rgb: &RgbImage, dets: &[Detection], min_score: f32) -> RgbImage {
    let mut img = rgb.clone();
    for d in dets.iter().filter(|d| d.score >= min_score) {
        let b = d.bbox.map(|v| v.round() as i64);
        draw_box_outline(&mut img, b, 3, label_color((d.class + 1) as u16));
    }
    img
}

/// Labels blended into `rgb`.
pub fn labels_picture(rgb: &RgbImage, labels: &ClassMap) -> RgbImage {
    overlay_labels(rgb, labels)
}

/// The target's mask, the grasp contact (white disc) and its approach (a
/// 6 cm white line towards the contact), projected into the colour camera.
pub fn grasp_picture(
    rgb: &RgbImage,
    mask: &[f32],
    cam: &CameraIntrinsics,
    world_from_camera: &Isometry3<f64>,
    contact: Option<(Point3<f64>, Vector3<f64>)>,
) -> RgbImage {
    let labels: Vec<u16> = mask.iter().map(|&m| u16::from(m > 0.5)).collect();
    let mut img = match ClassMap::new(rgb.width(), rgb.height(), labels) {
        Ok(l) => overlay_labels(rgb, &l),
        Err(_) => rgb.clone(),
    };
    if let Some((c, approach)) = contact {
        let to_px = |p: Point3<f64>| cam.project(&(world_from_camera.inverse() * p)).map(|q| (q.x, q.y));
        if let (Some(a), Some(b)) = (to_px(c - approach * 0.06), to_px(c)) {
            draw_line(&mut img, a, b, 3.0, [255, 255, 255]);
            draw_disc(&mut img, b, 7.0, [0, 0, 0]);
            draw_disc(&mut img, b, 5.0, [255, 255, 255]);
        }
    }
    img
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(|| "–".into(), |v| format!("{v:.3}"))
}

/// Horizontal bars of per-object F1 (SVG), one row per object.
fn bar_chart(rows: &[(String, Option<f64>, Option<f64>)], legend: [&str; 2]) -> String {
    let (w, label_w, row_h) = (720.0, 260.0, 22.0);
    let h = row_h * rows.len() as f64 + 30.0;
    let mut s = format!(r#"<svg width="{w}" height="{h}" xmlns="http://www.w3.org/2000/svg" font-size="12">"#);
    let bar_w = w - label_w - 60.0;
    for (i, (name, a, b)) in rows.iter().enumerate() {
        let y = 20.0 + i as f64 * row_h;
        let _ = write!(s, r#"<text x="{}" y="{}" text-anchor="end">{}</text>"#, label_w - 6.0, y + 13.0, esc(name));
        for (k, (v, colour)) in [(a, "#3a78c2"), (b, "#e0a030")].into_iter().enumerate() {
            let v = v.unwrap_or(0.0).clamp(0.0, 1.0);
            let _ = write!(
                s,
                r#"<rect x="{label_w}" y="{}" width="{:.1}" height="8" fill="{colour}"/>"#,
                y + 2.0 + 9.0 * k as f64,
                v * bar_w
            );
        }
        let _ = write!(s, r#"<text x="{:.1}" y="{}">{}</text>"#, label_w + bar_w + 6.0, y + 13.0, opt(*b));
    }
    let _ = write!(
        s,
        r##"<rect x="{label_w}" y="2" width="10" height="8" fill="#3a78c2"/><text x="{}" y="10">{}</text><rect x="{}" y="2" width="10" height="8" fill="#e0a030"/><text x="{}" y="10">{} (value shown)</text></svg>"##,
        label_w + 14.0,
        legend[0],
        label_w + 200.0,
        label_w + 214.0,
        legend[1]
    );
    s
}

fn figures_html(title: &str, f: &Figures) -> String {
    let mut s = format!("<h3>{}</h3>", esc(title));
    let _ = write!(
        s,
        "<table><tr><th>test frames</th><th>detection mAP uninformed</th><th>detection mAP informed</th><th>localisation F1</th><th>pixel F1 segmentation (informed / uninformed)</th><th>pixel F1 combined (informed / uninformed)</th></tr>\
         <tr><td>{}</td><td>{:.3}</td><td>{:.3}</td><td>{:.3}</td><td>{:.3} / {:.3}</td><td>{:.3} / {:.3}</td></tr></table>",
        f.frames,
        f.uninformed_map,
        f.informed_map,
        f.localization_f1,
        f.pixel_f1_seg[0],
        f.pixel_f1_seg[1],
        f.pixel_f1_combined[0],
        f.pixel_f1_combined[1]
    );
    let rows: Vec<(String, Option<f64>, Option<f64>)> = f
        .per_object
        .iter()
        .map(|r| (format!("{} ({})", r.object, r.frames), r.pixel_f1_seg[0], r.pixel_f1_combined[0]))
        .collect();
    s += "<p>Per-object pixel F1 (informed):</p>";
    s += &bar_chart(&rows, ["segmentation alone", "combined with detection"]);
    s += "<details><summary>per-object table</summary><table><tr><th>object</th><th>frames</th><th>AP informed</th><th>localisation F1</th><th>pixel F1 seg</th><th>pixel F1 combined</th></tr>";
    for r in &f.per_object {
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(&r.object),
            r.frames,
            opt(r.informed_ap.map(f64::from)),
            opt(r.localization_f1.map(f64::from)),
            opt(r.pixel_f1_seg[0]),
            opt(r.pixel_f1_combined[0])
        );
    }
    s + "</table></details>"
}

fn picks_html(picks: &[PickRow]) -> String {
    let mut s = String::from(
        "<table><tr><th>source</th><th>frame</th><th>object</th><th>result</th><th>grasp pixel</th><th>on the object</th><th>contact error</th><th>heuristic</th><th>total ms</th><th>picture</th></tr>",
    );
    for p in picks {
        let result = match &p.error {
            None => "picked".to_owned(),
            Some(e) => format!("<span class=bad>{}</span>", esc(e)),
        };
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td><a href=\"{}\"><img class=thumb src=\"{}\"></a></td></tr>",
            esc(&p.source),
            esc(&p.frame),
            esc(&p.object),
            result,
            p.pixel.map_or_else(|| "–".into(), |q| format!("({}, {})", q[0], q[1])),
            p.on_object.map_or("–", |b| if b { "yes" } else { "<span class=bad>no</span>" }),
            p.contact_error_m.map_or_else(|| "–".into(), |e| format!("{:.1} mm", e * 1e3)),
            p.heuristic.as_deref().unwrap_or("–"),
            p.total_ms.map_or_else(|| "–".into(), |t| format!("{t:.0}")),
            esc(&p.picture),
            esc(&p.picture)
        );
    }
    s + "</table>"
}

fn gallery_html(title: &str, items: &[(String, String)]) -> String {
    let mut s = format!("<h3>{}</h3><div class=grid>", esc(title));
    for (file, caption) in items {
        let _ = write!(
            s,
            "<figure><a href=\"{0}\"><img src=\"{0}\"></a><figcaption>{1}</figcaption></figure>",
            esc(file),
            esc(caption)
        );
    }
    s + "</div>"
}

/// Writes `report.html` and `summary.json` into `dir` (atomically).
///
/// # Errors
/// I/O errors.
pub fn write_report(dir: &Path, summary: &DemoSummary) -> anyhow::Result<()> {
    let mut h = String::from(
        "<!doctype html><html><head><meta charset=utf-8><title>clutter demo report</title><style>\
         body{font-family:sans-serif;max-width:1400px;margin:1em auto;padding:0 1em;color:#222}\
         table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #bbb;padding:3px 7px;font-size:13px}\
         th{background:#eee}.grid{display:flex;flex-wrap:wrap;gap:8px}figure{margin:0;width:320px}\
         figure img{width:320px;border:1px solid #999}figcaption{font-size:12px}.thumb{height:60px}\
         .bad{color:#b00}code{background:#f3f3f3;padding:1px 3px}</style></head><body>",
    );
    let s = summary;
    let _ = write!(
        h,
        "<h1>clutter demo</h1><p>The picking setup of Schwarz et al. (IJRR 2017) end to end on this machine: \
         synthetic APC shelf scenes (scene-sim, dual SR300 + stereo) and the shared real APC 2016 shelf bin. \
         Model <code>{}</code>: {} ({} training frames: {} synthetic + {} real; detector {} epochs, segmenter {} epochs; \
         training {:.0} s{}). Demo wall time {:.0} s.</p>",
        esc(&s.model_dir),
        if s.trained_now { "trained in this run" } else { "loaded from the cache (trained by an earlier run)" },
        s.train_frames[0] + s.train_frames[1],
        s.train_frames[0],
        s.train_frames[1],
        s.epochs[0],
        s.epochs[1],
        s.train_s,
        if s.trained_now { "" } else { ", earlier" },
        s.wall_s
    );
    h += "<h2>Detection and segmentation</h2>";
    h += &figures_html("Held-out viewpoints of the synthetic shelf scenes", &s.synthetic);
    h += &figures_html("Shared real APC 2016 bin, held-out frames 7–9", &s.real);
    h += "<h2>Picks</h2><p>Synthetic: the largest visible object of the synthetic scenes seen from fresh viewpoints \
          (contact error = distance of the chosen contact from the object's true surface). Real: each object of the bin in each held-out frame \
          (on the object = the grasp pixel lies on its labelled region).</p>";
    h += &picks_html(&s.picks);
    if let Some(rrd) = &s.recording {
        let _ = write!(
            h,
            "<p>Every stage of every pick, in 2-D and 3-D (camera, point cloud, grasp, arm) on a <code>pick</code> \
             timeline: <a href=\"{0}\">{0}</a>, for the rerun viewer 0.36 (<code>rerun {0}</code>).</p>",
            esc(rrd)
        );
    }
    for (title, items) in &s.galleries {
        h += &gallery_html(title, items);
    }
    h += "<h2>Stage checks</h2><pre>";
    h += &esc(&serde_json::to_string_pretty(&s.checks)?);
    h += "</pre><p>Raw figures: <a href=\"summary.json\">summary.json</a>.</p></body></html>";
    let write = |name: &str, text: &str| crate::annotate::store::write_atomic(&dir.join(name), text.as_bytes(), false);
    write("summary.json", &serde_json::to_string_pretty(summary)?)?;
    write("report.html", &h)
}
