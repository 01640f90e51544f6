#!/usr/bin/env bash
# Makes the bags in bags/: each a small simulated scan (332×262 px = scale 0.25,
# 160 line positions, 60 fps) recorded from the live suite over DDS, with the
# scan's ground truth (gt/) and the metrics the live pipeline measured on it
# (expected.json), which the bag replay test (nodes/tests/bag_replay.rs) checks
# a replay against. Run from anywhere; needs the release binaries and the
# Python environment's libonnxruntime (scripts/python-env.sh):
#   cargo build --release -p linematch-nodes && bash bags/make.sh [NAME ...]
# LINEMATCH_BIN overrides the binary (default ./target/release/linematch).
set -euo pipefail
cd "$(dirname "$0")/.."
venv="$(bash scripts/python-env.sh)"
ORT_DYLIB_PATH="$(ls "$venv"/lib/python3*/site-packages/onnxruntime/capi/libonnxruntime.so.* | head -1)"
export ORT_DYLIB_PATH
# name object seed
all="gnome gnome 1
test-field test-field 7
bust bust 3"
capture_topics=/tf_static,left/camera_info,right/camera_info,projector/camera_info,scan_events,left/texture,right/texture,left/image_raw,right/image_raw,frame_info
bin="${LINEMATCH_BIN:-./target/release/linematch}"
want="${*:-}"
while read -r name object seed; do
  if [ -n "$want" ] && ! [[ " $want " == *" $name "* ]]; then continue; fi
  dir="bags/$name"
  rm -rf "$dir" && mkdir -p "$dir"
  cmd=("$bin" launch config/launch/demo.yaml "--record=$dir/scan.mcap"
    -p stereo_capture.object:="$object" -p stereo_capture.seed:="$seed"
    -p stereo_capture.scale:=0.25 -p stereo_capture.line_positions:=160 -p stereo_capture.rate_hz:=60
    -p stereo_capture.output_dir:="$dir/gt" -p mesh_publisher.output_dir:="$dir/live"
    -p line_matcher.method:=spacetime -p gan_refiner.model:=models/linematchgan.onnx
    -p bag_recorder.topics:="$capture_topics")
  echo "== $name: ${cmd[*]}"
  "${cmd[@]}" </dev/null
  python3 - "$dir" "${cmd[*]}" <<'PY'
import json, sys
d, cmd = sys.argv[1], sys.argv[2]
m = json.load(open(f"{d}/live/scan_0000/metrics.json"))
out = {
    "command": cmd,
    "note": "metrics of the live run (capture, spacetime matcher, shipped LineMatchGAN, mesh_publisher over DDS) that recorded this bag; EPE and SD over the refined flow's own pixels (valid in the ground truth and in the published flow)",
    "points": m["points"],
    "triangles": m["triangles"],
    "epe_own_mean_px": m["evaluation"]["epe"]["mean_px"],
    "epe_own_coverage": m["evaluation"]["epe"]["coverage"],
    "sd_own_mean_mm": m["evaluation"]["surface"]["mean_mm"],
}
json.dump(out, open(f"{d}/expected.json", "w"), indent=2)
print(json.dumps(out, indent=2))
PY
  rm -rf "$dir/live"
done <<< "$all"
