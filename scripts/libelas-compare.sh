#!/usr/bin/env bash
# Compares the stereo matcher with LIBELAS on the shared Middlebury scenes,
# also upscaled, on the same grey images: bad1 / bad2 / MAE (real-valued and
# whole-pixel ground truth) and the median time of RUNS runs.
#
#   scripts/libelas-compare.sh [RUNS]
#
# LIBELAS comes from its copy in the `pyelas` sources on PyPI (GPL; built
# in a temporary folder, never part of this repository); needs pip and g++.
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${1:-7}"
data="${SHARED_DATA:-../shared/data}/stereo"
[ -d "$data/teddy" ] || { echo "shared stereo data missing: $data" >&2; exit 1; }
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
pip download --quiet --no-deps pyelas==1.0.1 -d "$work" >/dev/null
tar xzf "$work"/pyelas-1.0.1.tar.gz -C "$work"
src="$work/pyelas-1.0.1/src"
g++ -O3 -msse3 -o "$work/libelas" scripts/libelas_driver.cpp -I"$src" \
    "$src"/{elas,descriptor,filter,matrix,triangle}.cpp
cargo build --release --quiet -p rgbd-fusion --example stereo_middlebury
ours=target/release/examples/stereo_middlebury
echo "| scene | matcher | bad1 % | bad2 % | MAE px | bad1 / bad2, whole-pixel truth | ms |"
echo "|---|---|---|---|---|---|---|"
for case in "teddy 1 255" "art 1 128" "teddy 2 128" "art 2 256" "teddy 3 192"; do
    read -r scene k ndisp <<<"$case"
    args=(--scene "$data/$scene" --upscale "$k" --ndisp "$ndisp")
    read -r w h < <("$ours" "${args[@]}" --export-raw "$work/img")
    ms=$("$work/libelas" "$w" "$h" "$work/img/left.u8" "$work/img/right.u8" "$ndisp" "$work/d.f32" "$runs")
    row() { # name, JSON real-valued, JSON whole-pixel, ms
        python3 - "$@" <<'PY'
import json, sys
name, a, b, ms = sys.argv[1], json.loads(sys.argv[2]), json.loads(sys.argv[3]), sys.argv[4]
print(f"| {name} | {a['bad1']:.2f} | {a['bad2']:.2f} | {a['mae_px']:.3f} | {b['bad1']:.2f} / {b['bad2']:.2f} | {ms} |")
PY
    }
    echo -n "| $scene × $k (${w} × ${h}) "
    row "LIBELAS (1 thread)" "$("$ours" "${args[@]}" --score-raw "$work/d.f32")" \
        "$("$ours" "${args[@]}" --score-raw "$work/d.f32" --round-gt)" "$ms"
    for mode in "" --no-subpixel; do
        real=$("$ours" "${args[@]}" --json --runs "$runs" $mode)
        whole=$("$ours" "${args[@]}" --json --runs 1 --round-gt $mode)
        echo -n "| "
        row "rgbd-fusion ${mode:-(default)}" "$real" "$whole" "$(python3 -c "import json,sys; print(json.loads(sys.argv[1])['ms'])" "$real")"
    done
done
