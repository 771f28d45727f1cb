#!/usr/bin/env bash
# Fuzzes every reader of the workspace with cargo-fuzz (libFuzzer):
#
#     scripts/fuzz.sh [SECONDS]          # each target SECONDS (default 600)
#     FUZZ_TARGETS="depth_png pfm" scripts/fuzz.sh 60
#
# Installs cargo-fuzz from crates.io when missing. Uses a nightly toolchain
# with AddressSanitizer when one is installed, otherwise the stable one
# without a sanitizer (safe Rust: the sanitizer adds little but speed loss).
# Corpora start from fuzz/seeds/TARGET plus files of the shared data sets
# ($CLUTTER_SHARED_DATA or ../shared/data) and grow in fuzz/corpus/TARGET;
# crashes land in fuzz/artifacts/TARGET. Prints a table: target, seconds,
# executions, coverage (libFuzzer's `cov`), crashes.
set -euo pipefail
cd "$(dirname "$0")/.."
SECS="${1:-600}"
ALL="depth_png color_image label_png pfm cam_info camera_files weights urdf motion_yaml coco dataset_json"
TARGETS="${FUZZ_TARGETS:-$ALL}"
DATA="${CLUTTER_SHARED_DATA:-../shared/data}"

command -v cargo-fuzz >/dev/null || cargo install --locked cargo-fuzz
if rustup toolchain list 2>/dev/null | grep -q '^nightly'; then
    FUZZ=(cargo +nightly fuzz)
    SAN=address
else
    # cargo-fuzz's flags need unstable options; without a sanitizer the
    # stable compiler accepts them under RUSTC_BOOTSTRAP.
    export RUSTC_BOOTSTRAP=1
    FUZZ=(cargo fuzz)
    SAN=none
fi

seed() { # seed TARGET FILE...: copies existing files into the corpus
    local t="$1"
    shift
    mkdir -p "fuzz/corpus/$t"
    for f in "$@"; do
        [[ -f "$f" ]] && cp "$f" "fuzz/corpus/$t/shared-$(echo "$f" | tr '/' '_')"
    done
    return 0
}
for t in $TARGETS; do
    mkdir -p "fuzz/corpus/$t"
    [[ -d "fuzz/seeds/$t" ]] && cp fuzz/seeds/"$t"/* "fuzz/corpus/$t/"
done
APC="$DATA/apc2016-shelf-bin-b"
seed depth_png "$APC/frame-000000.depth.png" "$APC/raw/frame-000000.depth.png" "$DATA/hha-nyu/0.png"
seed color_image "$APC/frame-000000.color.png" "$DATA/effnet-lite0-golden/cat_224.png"
seed label_png "$APC/segm/frame-000000.segm.png"
seed cam_info "$APC/cam.info.txt"
seed urdf ur10-kinematics/urdf/ur10_suction.urdf
seed motion_yaml ur10-kinematics/motions/reach_bin_e.yaml
for f in "$DATA"/stereo/*/calib.txt; do seed pfm "$f"; done
# A 4 × 2 little-endian PFM (one infinite value), written here rather than
# kept as a binary file in the tree.
python3 -c 'import struct,sys; sys.stdout.buffer.write(b"Pf\n4 2\n-1.0\n" + struct.pack("<8f", 1, 2.5, float("inf"), 0, 3, 4, 5, 6))' \
    >fuzz/corpus/pfm/small.pfm
if [[ " $TARGETS " == *" weights "* ]]; then
    python3 cnn-backbones/tests/gen_vgg_pth.py fuzz/corpus/weights/vgg-zip.pth >/dev/null
fi

mkdir -p fuzz/logs
printf '| target | seconds | executions | coverage | crashes |\n|---|---|---|---|---|\n' >fuzz/logs/table.md
for t in $TARGETS; do
    log="fuzz/logs/$t.log"
    # -max_len keeps mutation fast next to the full-size shared images;
    # -rss_limit_mb leaves room for the 1 GiB decode bound.
    "${FUZZ[@]}" run --sanitizer "$SAN" "$t" "fuzz/corpus/$t" -- \
        -max_total_time="$SECS" -max_len=131072 -rss_limit_mb=4096 -timeout=20 -print_final_stats=1 \
        >"$log" 2>&1 || true
    execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
    cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*' || echo "?")
    crashes=$(find "fuzz/artifacts/$t" -type f 2>/dev/null | wc -l)
    printf '| %s | %s | %s | %s | %s |\n' "$t" "$SECS" "${execs:-?}" "${cov:-?}" "$crashes" | tee -a fuzz/logs/table.md
done
cat fuzz/logs/table.md
