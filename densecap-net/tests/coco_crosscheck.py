"""Cross-checks `coco_eval` (this crate's COCO AP50) against pycocotools on
random ground truth (a tenth of it crowd annotations, which both ignore) and
detections. Not run by `cargo test` (pycocotools is
a Python package); run by hand:

    pip install pycocotools
    cargo build --release -p densecap-net --example coco_eval
    python3 densecap-net/tests/coco_crosscheck.py target/release/examples/coco_eval 50
"""
import contextlib, io, json, os, random, subprocess, sys, tempfile

from pycocotools.coco import COCO
from pycocotools.cocoeval import COCOeval


def case(rng, path):
    images = [{"id": i + 1, "width": 640, "height": 480} for i in range(rng.randint(1, 8))]
    cats = [{"id": c + 1, "name": f"c{c}"} for c in range(rng.randint(1, 5))]
    anns, dets = [], []
    for im in images:
        for _ in range(rng.randint(0, 6)):
            x, y = rng.uniform(0, 500), rng.uniform(0, 380)
            w, h = rng.uniform(5, 140), rng.uniform(5, 100)
            c = rng.choice(cats)["id"]
            crowd = int(rng.random() < 0.1)
            if crowd:
                w, h = 2 * w, 2 * h
            anns.append({"id": len(anns) + 1, "image_id": im["id"], "category_id": c,
                         "bbox": [x, y, w, h], "area": w * h, "iscrowd": crowd})
            for _ in range(rng.randint(0, 3)):  # near-duplicates and misses
                j = rng.uniform(-0.3, 0.3)
                dets.append({"image_id": im["id"], "category_id": c if rng.random() < 0.8 else rng.choice(cats)["id"],
                             "bbox": [x + j * w, y + j * h, w * (1 + j / 2), h], "score": round(rng.random(), 2)})
        for _ in range(rng.randint(0, 3)):  # false positives
            dets.append({"image_id": im["id"], "category_id": rng.choice(cats)["id"],
                         "bbox": [rng.uniform(0, 500), rng.uniform(0, 380), 30, 30], "score": round(rng.random(), 2)})
    gt = {"images": images, "annotations": anns, "categories": cats}
    json.dump(gt, open(os.path.join(path, "gt.json"), "w"))
    json.dump(dets, open(os.path.join(path, "dets.json"), "w"))
    return any(not a["iscrowd"] for a in anns) and bool(dets)


def pycoco_ap50(path):
    with contextlib.redirect_stdout(io.StringIO()):
        gt = COCO(os.path.join(path, "gt.json"))
        dt = gt.loadRes(os.path.join(path, "dets.json"))
        e = COCOeval(gt, dt, "bbox")
        e.evaluate(); e.accumulate(); e.summarize()
    return e.stats[1]


def main():
    exe, n = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 50
    rng = random.Random(7)
    worst, checked = 0.0, 0
    while checked < n:
        with tempfile.TemporaryDirectory() as d:
            if not case(rng, d):
                continue
            ref = pycoco_ap50(d)
            out = json.loads(subprocess.check_output([exe, os.path.join(d, "gt.json"), os.path.join(d, "dets.json")]))
            worst = max(worst, abs(out["coco_ap50"] - ref))
            checked += 1
            if abs(out["coco_ap50"] - ref) > 1e-4:
                print("MISMATCH", out["coco_ap50"], ref, open(os.path.join(d, "gt.json")).read()[:200])
    print(f"{checked} random cases, max |ours - pycocotools| = {worst:.2e}")


if __name__ == "__main__":
    main()
