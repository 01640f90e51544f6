#!/usr/bin/env bash
# The main job: one full-size simulated scan (gnome, 1328×1048, 640 line positions)
# through the four ROS 2 nodes over DDS (stereo_capture → line_matcher (spacetime)
# → gan_refiner (the shipped LineMatchGAN, models/linematchgan.onnx) →
# mesh_publisher), to a mesh and a metrics report under out/demo/scan_0000/ and an
# MCAP bag of every topic (out/demo/scan.mcap, --record) and a rerun recording
# (out/demo/scan.rrd, --rerun: rerun_bridge, docs/rerun.md); then
# the same object through the library with every matcher and refiner for the
# comparison table (out/demo/compare/report.md). Installs what it needs: the cached
# Python environment whose onnxruntime wheel provides libonnxruntime.so.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v cargo >/dev/null || { echo "cargo is required (https://rustup.rs)"; exit 1; }
venv="$(bash scripts/python-env.sh)"
ORT_DYLIB_PATH="$(ls "$venv"/lib/python3*/site-packages/onnxruntime/capi/libonnxruntime.so.* | head -1)"
export ORT_DYLIB_PATH
cargo build --release --locked -p linematch-nodes -p linematch-rerun
rm -rf out/demo
# 10 fps, not the cameras' 120: on a 2-core machine the capture, the matcher,
# the recorder, the rerun bridge and DDS share the cores. Measured here (README
# "Known limits"): at 120 fps without recorder and bridge 397 of 640 pairs were
# lost; at 20 fps with both, on a fresh machine, most pairs were lost (with only one
# of them 640 of 640); at 10 fps with both 640 of 640 and every message recorded,
# at 4 MiB and at 8 MiB. With the kernel's socket receive limit below the 8 MiB
# DDS asks for, full-size products can stall (docs/nodes.md, kernel buffers).
# The nodes warn; this says it once.
rmem="$(cat /proc/sys/net/core/rmem_max 2>/dev/null || echo 0)"
if [ "$rmem" -lt 8388608 ]; then
  echo "note: net.core.rmem_max is $rmem; for full-size scans set it to at least 8388608:" \
       "sudo sysctl -w net.core.rmem_max=8388608 net.core.wmem_max=8388608 (docs/nodes.md)"
fi
./target/release/linematch launch config/launch/demo.yaml \
  -p line_matcher.method:=spacetime -p gan_refiner.model:=models/linematchgan.onnx \
  -p stereo_capture.rate_hz:=10 --record --rerun "$@"
./target/release/linematch scan --object gnome --out out/demo/compare --force --refine models/linematchgan.onnx
echo "through the nodes: out/demo/scan_0000/{mesh.ply,mesh.stl,report.md,metrics.json}"
echo "comparison of all methods: out/demo/compare/report.md"
echo "MCAP bag of the scan: out/demo/scan.mcap (linematch bag info out/demo/scan.mcap; Foxglove; docs/bags.md)"
echo "rerun recording: out/demo/scan.rrd (pip install rerun-sdk==0.36.3 && rerun out/demo/scan.rrd; docs/rerun.md)"
