#!/usr/bin/env bash
# The main job: one full-size simulated scan (gnome, 1328×1048, 640 line positions)
# swept at the cameras' 120 fps through the four ROS 2 nodes composed in
# scanner_container (stereo_capture → line_matcher (spacetime) → gan_refiner (the
# shipped LineMatchGAN, models/linematchgan.onnx) → mesh_publisher), to a mesh and
# a metrics report under out/demo/scan_NNNN/ (ids go on across runs), an MCAP bag of every message
# (out/demo/scan.mcap) and a rerun recording made from it (out/demo/scan.rrd,
# docs/rerun.md); then a part with a simulated dent scanned and inspected against
# its nominal CAD, ending with the verdict (out/inspect/, docs/inspect.md); then
# the gnome through the library with every matcher and refiner for the
# comparison table (out/demo/compare/report.md). Installs what it needs: the cached
# Python environment whose onnxruntime wheel provides libonnxruntime.so.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v cargo >/dev/null || { echo "cargo is required (https://rustup.rs)"; exit 1; }
venv="$(bash scripts/python-env.sh)"
ORT_DYLIB_PATH="$(ls "$venv"/lib/python3*/site-packages/onnxruntime/capi/libonnxruntime.so.* | head -1)"
export ORT_DYLIB_PATH
cargo build --release --locked -p linematch-nodes -p linematch-rerun
rm -rf out/demo out/inspect
# 1. The gnome at the cameras' 120 fps through scanner_container (the four nodes
#    in one process, frames handed over in memory, the sweep prerendered so it
#    goes out at the camera rate; config/launch/container.yaml), recorded
#    in-process to out/demo/scan.mcap.
./target/release/linematch launch config/launch/container.yaml "$@"
# 2. The rerun recording, from that bag with the bridge's own step functions
#    (the bag holds every message; an outside DDS reader of the container at
#    120 fps gets the products but only part of the raw frames: README, Known
#    limits).
./target/release/rerun_bridge -p bag:=out/demo/scan.mcap -p rrd_path:=out/demo/scan.rrd
# 3. A part with a simulated 0.5 mm dent against its nominal CAD, scan to verdict
#    in one process with the inspector hosted (config/launch/inspect.yaml).
./target/release/linematch launch config/launch/inspect.yaml
# 4. The same gnome through the library with every matcher and refiner.
./target/release/linematch scan --object gnome --out out/demo/compare --force --refine models/linematchgan.onnx
scan_dir="$(ls -dt out/demo/scan_[0-9]*/ 2>/dev/null | head -1)"  # this run's scan: ids continue across runs
echo "through the nodes at 120 fps: ${scan_dir:-out/demo/scan_NNNN/}{mesh.ply,mesh.stl,report.md,metrics.json}"
echo "MCAP bag of the scan: out/demo/scan.mcap (linematch bag info out/demo/scan.mcap; Foxglove; docs/bags.md)"
echo "rerun recording: out/demo/scan.rrd (pip install rerun-sdk==0.36.3 && rerun out/demo/scan.rrd; docs/rerun.md)"
echo "comparison of all methods: out/demo/compare/report.md"
report="$(ls -dt out/inspect/inspection/*/ 2>/dev/null | head -1)"  # the newest part: ids continue across runs
if [ -n "$report" ] && [ -f "${report}inspection.json" ]; then
  verdict="$(grep -o '"verdict": *"[a-z]*"' "${report}inspection.json" | head -1 | sed 's/.*"\([a-z]*\)"$/\1/' | tr a-z A-Z)"
  echo "verdict on the dented stepped block against its nominal CAD (±0.1 mm): $verdict (report: ${report}report.html)"
else
  echo "inspection: no report under out/inspect/inspection/ (see the inspector's lines above)"
  exit 1
fi
