//! `clutter annotate`'s API on a copy of the shared APC bin with the labels
//! of frames 5–9 removed: listing, versioned atomic saves, the security
//! cases, segments, and labels carried from frames 0–4.

mod annotate_support;

use annotate_support::{copy_bin, request, serve, shared_bin};
use rgbd_fusion::io::{GrayImage, decode_gray8_png, encode_gray8_png};

fn label_png(w: u32, h: u32, f: impl Fn(u32, u32) -> u8) -> Vec<u8> {
    let data = (0..w * h).map(|i| f(i % w, i / w)).collect();
    encode_gray8_png(&GrayImage { width: w, height: h, data }).unwrap()
}

#[test]
fn listing_saving_conflicts_and_bad_requests() {
    let Some(src) = shared_bin() else { return };
    let dir = std::env::temp_dir().join(format!("annotate-api-{}", std::process::id()));
    copy_bin(&src, &dir);
    let s = serve(&dir);

    // Listing.
    let r = s.call("GET", "/api/frames", &[], b"");
    assert_eq!(r.status, 200);
    let v = r.json();
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 10);
    assert_eq!(frames[0]["id"], "000000");
    let labelled: Vec<bool> = frames.iter().map(|f| f["labelled"].as_bool().unwrap()).collect();
    assert_eq!(labelled, [true, true, true, true, true, false, false, false, false, false]);
    assert_eq!(v["classes"].as_array().unwrap().len(), 39);
    assert_eq!(v["objects"].as_array().unwrap().len(), 4);

    // Token and Host header.
    assert_eq!(request(&s.addr, "GET", "/api/frames", &[("Host", &s.addr)], b"").status, 401);
    let wrong = format!("Bearer {}", "0".repeat(s.token.len()));
    assert_eq!(
        request(&s.addr, "GET", "/api/frames", &[("Host", &s.addr), ("Authorization", &wrong)], b"").status,
        401
    );
    let q = format!("/api/frames?token={}", s.token);
    assert_eq!(request(&s.addr, "GET", &q, &[("Host", &s.addr)], b"").status, 200);
    let r = request(&s.addr, "GET", &q, &[("Host", "evil.example:80")], b"");
    assert_eq!(r.status, 403);
    assert!(r.json()["error"].as_str().unwrap().contains("Host"));
    // The page itself needs the token too.
    assert_eq!(request(&s.addr, "GET", "/", &[("Host", &s.addr)], b"").status, 401);
    let page = request(&s.addr, "GET", &format!("/?token={}", s.token), &[("Host", &s.addr)], b"");
    assert_eq!(page.status, 200);
    assert!(String::from_utf8_lossy(&page.body).contains("<canvas"));

    // Paths: traversal, encoded dots, unknown frames and routes.
    for (path, status) in [
        ("/api/frames/../../etc/passwd", 400),
        ("/api/frames/%2e%2e/labels", 400),
        ("/api/frames/000001/../../../cam.info.txt", 400),
        ("//etc/passwd", 400),
        ("/api/frames/999999/labels", 404),
        ("/api/frames/frame-000001/labels", 404),
        ("/api/nothing", 404),
        ("/etc/passwd", 404),
    ] {
        let r = s.call("GET", path, &[], b"");
        assert_eq!(r.status, status, "{path}: {}", String::from_utf8_lossy(&r.body));
        assert!(r.json()["error"].is_string());
    }

    // Labels of an unlabelled frame: empty, version "empty".
    let r = s.call("GET", "/api/frames/000005/labels", &[], b"");
    assert_eq!((r.status, r.header("etag")), (200, Some("\"empty\"")));
    let empty = decode_gray8_png(&r.body, "labels", Some((640, 480))).unwrap();
    assert!(empty.data.iter().all(|&v| v == 0));

    // A save: exactly these pixels on disk, a new version, annotations.json.
    let body = label_png(640, 480, |x, y| if (100..200).contains(&x) && (50..90).contains(&y) { 6 * 8 } else { 0 });
    let missing_if_match = s.call("PUT", "/api/frames/000005/labels", &[], &body);
    assert_eq!(missing_if_match.status, 428);
    let r = s.call("PUT", "/api/frames/000005/labels", &[("If-Match", "\"empty\"")], &body);
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    let v1 = r.json()["version"].as_str().unwrap().to_owned();
    let path = dir.join("segm/frame-000005.segm.png");
    let on_disk = rgbd_fusion::io::read_gray8_png(&path).unwrap();
    assert_eq!(on_disk.data, decode_gray8_png(&body, "body", None).unwrap().data);
    assert_eq!(s.call("GET", "/api/frames/000005/labels", &[], b"").header("etag"), Some(format!("\"{v1}\"").as_str()));
    let coco: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("annotations.json")).unwrap()).unwrap();
    let ann: Vec<_> = coco["annotations"].as_array().unwrap().iter().filter(|a| a["image_id"] == 6).collect();
    assert_eq!(ann.len(), 1);
    assert_eq!((ann[0]["category_id"].as_u64(), ann[0]["area"].as_u64()), (Some(8), Some(4000)));
    assert_eq!(ann[0]["bbox"], serde_json::json!([100, 50, 100, 40]));
    assert_eq!(coco["images"].as_array().unwrap().len(), 6);

    // Difficult classes: listed, written beside the labels, `iscrowd` in
    // the COCO file, read back by the detector's loader; an empty list
    // removes the file.
    assert_eq!(s.call("GET", "/api/frames", &[], b"").json()["frames"][5]["difficult"], serde_json::json!([]));
    let stems = "creativity_chenille_stems";
    let put = |body: &str| s.call("PUT", "/api/frames/000005/difficult", &[], body.as_bytes());
    let r = put(&format!("{{\"classes\": [\"{stems}\", \"{stems}\"]}}"));
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    assert_eq!(r.json()["classes"], serde_json::json!([stems]));
    assert_eq!(s.call("GET", "/api/frames", &[], b"").json()["frames"][5]["difficult"], serde_json::json!([stems]));
    let listed = dir.join("segm/frame-000005.difficult.txt");
    assert!(std::fs::read_to_string(&listed).unwrap().lines().any(|l| l == stems));
    let crowd = || -> Vec<u64> {
        let coco: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("annotations.json")).unwrap()).unwrap();
        coco["annotations"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|a| a["image_id"] == 6)
            .map(|a| a["iscrowd"].as_u64().unwrap())
            .collect()
    };
    assert_eq!(crowd(), [1]);
    let classes: Vec<String> =
        v["classes"].as_array().unwrap().iter().map(|c| c.as_str().unwrap().to_owned()).collect();
    let frames = densecap_net::data::load_toolbox_frames(&dir, &classes, Some(5..6), false, 0).unwrap();
    assert_eq!((frames[0].objects.len(), frames[0].difficult.len()), (1, 1));
    assert!(frames[0].ground_truth()[0].difficult);
    for bad in ["{\"classes\": [\"no_such_object\"]}", "{\"names\": []}", "[1]"] {
        assert_eq!(put(bad).status, 400, "{bad}");
    }
    assert_eq!(s.call("PUT", "/api/frames/999999/difficult", &[], b"{\"classes\": []}").status, 404);
    assert!(listed.is_file(), "a refused request keeps the list");
    assert_eq!(put("{\"classes\": []}").status, 200);
    assert!(!listed.exists());
    assert_eq!(crowd(), [0]);

    // A save based on an older version is refused; the file stays.
    let other = label_png(640, 480, |_, _| 6);
    let r = s.call("PUT", "/api/frames/000005/labels", &[("If-Match", "\"empty\"")], &other);
    assert_eq!(r.status, 409);
    assert!(r.json()["error"].as_str().unwrap().contains("changed on disk"));
    assert_eq!(rgbd_fusion::io::read_gray8_png(&path).unwrap().data, on_disk.data);

    // A second save keeps the first as the backup.
    let r = s.call("PUT", "/api/frames/000005/labels", &[("If-Match", &format!("\"{v1}\""))], &other);
    assert_eq!(r.status, 200);
    let bak = rgbd_fusion::io::read_gray8_png(dir.join("segm/frame-000005.segm.png.bak")).unwrap();
    assert_eq!(bak.data, on_disk.data);
    let v2 = r.json()["version"].as_str().unwrap().to_owned();

    // A crash while writing (the temporary file cannot be created) leaves
    // the saved file and its version as they were.
    let tmp = dir.join("segm/.frame-000005.segm.png.tmp");
    std::fs::create_dir_all(&tmp).unwrap();
    let r = s.call("PUT", "/api/frames/000005/labels", &[("If-Match", &format!("\"{v2}\""))], &body);
    assert_eq!(r.status, 500);
    std::fs::remove_dir(&tmp).unwrap();
    assert!(rgbd_fusion::io::read_gray8_png(&path).unwrap().data.iter().all(|&v| v == 6));
    assert_eq!(s.call("GET", "/api/frames/000005/labels", &[], b"").header("etag"), Some(format!("\"{v2}\"").as_str()));

    // Bad bodies: wrong size, not a PNG, a value that names no class,
    // a huge declared image, an oversize body.
    let v2h = format!("\"{v2}\"");
    for (what, bad) in [
        ("size", label_png(320, 240, |_, _| 0)),
        ("png", b"not a png".to_vec()),
        ("value", label_png(640, 480, |x, _| if x == 3 { 7 } else { 0 })),
        ("class", label_png(640, 480, |x, _| if x == 3 { 6 * 40 } else { 0 })),
    ] {
        let r = s.call("PUT", "/api/frames/000005/labels", &[("If-Match", &v2h)], &bad);
        assert_eq!(r.status, 400, "{what}: {}", String::from_utf8_lossy(&r.body));
    }
    let mut huge = label_png(1, 1, |_, _| 0);
    huge[16..24].copy_from_slice(&[0, 1, 0x86, 0xa0, 0, 1, 0x86, 0xa0]); // 100000 × 100000
    assert_eq!(s.call("PUT", "/api/frames/000005/labels", &[("If-Match", &v2h)], &huge).status, 400);
    let big = vec![0u8; clutter_pipeline::annotate::MAX_BODY_BYTES + 1];
    assert_eq!(s.call("PUT", "/api/frames/000005/labels", &[("If-Match", &v2h)], &big).status, 413);
    let r = s.call("POST", "/api/propagate", &[], b"{\"from\": [\"000000\"]}");
    assert_eq!(r.status, 400);
    assert_eq!(s.call("POST", "/api/propagate", &[], b"{\"from\": [\"000007\"], \"to\": [\"000008\"]}").status, 400);
    assert_eq!(s.call("GET", "/api/frames/000008/proposed", &[], b"").status, 404);

    // Still serving after all that.
    assert_eq!(s.call("GET", "/api/frames", &[], b"").status, 200);
    drop(s);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn segments_and_carried_labels() {
    let Some(src) = shared_bin() else { return };
    let dir = std::env::temp_dir().join(format!("annotate-carry-{}", std::process::id()));
    copy_bin(&src, &dir);
    let s = serve(&dir);
    let r = s.call("GET", "/api/frames/000006/segments", &[], b"");
    assert_eq!(r.status, 200);
    assert_eq!(&r.body[1..4], b"PNG");
    let from: Vec<String> = (0..5).map(|i| format!("00000{i}")).collect();
    let req = serde_json::json!({"from": from, "to": ["000006"]}).to_string();
    let r = s.call("POST", "/api/propagate", &[], req.as_bytes());
    assert_eq!(r.status, 200, "{}", String::from_utf8_lossy(&r.body));
    let v = r.json();
    assert_eq!(v["done"], serde_json::json!(["000006"]));
    assert!(v["ms"].as_f64().unwrap() > 0.0);
    let r = s.call("GET", "/api/frames/000006/proposed", &[], b"");
    let carried = decode_gray8_png(&r.body, "proposed", Some((640, 480))).unwrap();
    let truth = rgbd_fusion::io::read_gray8_png(src.join("segm/frame-000006.segm.png")).unwrap();
    let mut ious = Vec::new();
    for k in [8u8, 19, 22, 24].map(|k| k * 6) {
        let inter = carried.data.iter().zip(&truth.data).filter(|(a, b)| **a == k && **b == k).count();
        let union = carried.data.iter().zip(&truth.data).filter(|(a, b)| **a == k || **b == k).count();
        ious.push(inter as f64 / union.max(1) as f64);
    }
    let mean = ious.iter().sum::<f64>() / 4.0;
    assert!(mean > 0.65, "IoU per object {ious:?}");
    drop(s);
    let _ = std::fs::remove_dir_all(&dir);
}
