//! `clutter annotate` in headless Chromium (Debian `chromium` and npm's
//! `playwright-core`, which `scripts/test.sh` installs into
//! `target/npm`): a polygon drawn with the mouse, a segment clicked, a
//! save, a class ticked difficult and a reload; the PNG on disk must hold
//! exactly those pixels and the difficult list that class.
//! Skipped when Node, Chromium or playwright-core are missing, except
//! under CI.

mod annotate_support;

use std::path::PathBuf;
use std::process::Command;

use annotate_support::{copy_bin, serve, shared_bin};

fn playwright() -> Option<PathBuf> {
    let dir = std::env::var_os("CLUTTER_PLAYWRIGHT_CORE").map(PathBuf::from).unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/npm/node_modules/playwright-core")
    });
    let chromium = std::path::Path::new("/usr/bin/chromium").is_file();
    let node = Command::new("node").arg("--version").output().is_ok_and(|o| o.status.success());
    if dir.join("package.json").is_file() && chromium && node {
        return Some(dir);
    }
    let why = format!("node {node}, /usr/bin/chromium {chromium}, playwright-core at {}", dir.display());
    assert!(std::env::var_os("CI").is_none(), "browser test cannot run under CI: {why}");
    eprintln!("SKIPPED: {why} (scripts/test.sh installs playwright-core)");
    None
}

/// Pixel centres inside the polygon, even–odd rule (the page's rule).
fn polygon_mask(poly: &[[f64; 2]], w: usize, h: usize) -> Vec<bool> {
    let mut m = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
            let mut inside = false;
            for i in 0..poly.len() {
                let ([x0, y0], [x1, y1]) = (poly[i], poly[(i + 1) % poly.len()]);
                if (y0 <= py) != (y1 <= py) && px < x0 + (py - y0) * (x1 - x0) / (y1 - y0) {
                    inside = !inside;
                }
            }
            m[y * w + x] = inside;
        }
    }
    m
}

#[test]
fn draw_click_save_reload_in_a_browser() {
    let Some(src) = shared_bin() else { return };
    let Some(pw) = playwright() else { return };
    let dir = std::env::temp_dir().join(format!("annotate-browser-{}", std::process::id()));
    copy_bin(&src, &dir);
    let s = serve(&dir);
    let shot =
        std::env::var_os("CLUTTER_ANNOTATE_SCREENSHOT").map(PathBuf::from).unwrap_or_else(|| dir.with_extension("png"));
    let out = Command::new("node")
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/annotate_e2e.mjs"))
        .args([s.url.as_str(), shot.to_str().unwrap()])
        .env("PLAYWRIGHT_CORE", &pw)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}\n{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let poly: Vec<[f64; 2]> = serde_json::from_value(v["polygon"].clone()).unwrap();
    let asked: Vec<[f64; 2]> = serde_json::from_value(v["requested"].clone()).unwrap();
    assert_eq!(poly.len(), 4);
    // The mouse lands where it was sent (to within a CSS pixel).
    assert!(poly.iter().zip(&asked).all(|(a, b)| (a[0] - b[0]).abs() < 1.0 && (a[1] - b[1]).abs() < 1.0), "{poly:?}");
    let (k_poly, k_seg) = (v["class_polygon"].as_u64().unwrap() as u8, v["class_segment"].as_u64().unwrap() as u8);
    assert_ne!(k_poly, k_seg);
    // The expected labels: the polygon, then the clicked segment over it.
    let seg = s.call("GET", "/api/frames/000005/segments", &[], b"");
    let (_, _, segments) = rgbd_fusion::io::decode_gray16_png(&seg.body, "segments").unwrap();
    let (cx, cy) = (v["segment_click"][0].as_f64().unwrap() as usize, v["segment_click"][1].as_f64().unwrap() as usize);
    let clicked = segments[cy * 640 + cx];
    assert!(clicked > 0, "the click must hit a segment");
    let mask = polygon_mask(&poly, 640, 480);
    let expected: Vec<u8> = (0..640 * 480)
        .map(|i| {
            if segments[i] == clicked {
                6 * k_seg
            } else if mask[i] {
                6 * k_poly
            } else {
                0
            }
        })
        .collect();
    let saved = rgbd_fusion::io::read_gray8_png(dir.join("segm/frame-000005.segm.png")).unwrap();
    let wrong = saved.data.iter().zip(&expected).filter(|(a, b)| a != b).count();
    assert_eq!(wrong, 0, "{wrong} pixels differ from the polygon + segment");
    let labelled = expected.iter().filter(|&&v| v > 0).count() as u64;
    assert_eq!(v["labelled_after_reload"].as_u64(), Some(labelled));
    // The second class (the segment's) ticked difficult: on disk, and ticked again after the reload.
    assert_eq!(v["difficult_checked_after_reload"], serde_json::json!([k_seg]));
    let classes = s.call("GET", "/api/frames", &[], b"").json()["classes"].clone();
    let listed = std::fs::read_to_string(dir.join("segm/frame-000005.difficult.txt")).unwrap();
    assert!(listed.lines().any(|l| l == classes[usize::from(k_seg) - 1]), "{listed}");
    drop(s);
    let _ = std::fs::remove_dir_all(&dir);
}
