#!/usr/bin/env bash
# The main job: a full-size scan of a built-in object on the simulator, matched
# with the paper's method and the spacetime method, refined by the shipped
# LineMatchGAN model (models/linematchgan.onnx), reconstructed to meshes and
# measured against ground truth. Output lands in out/demo/ (see README.md).
set -euo pipefail
cd "$(dirname "$0")/.."
command -v cargo >/dev/null || { echo "cargo is required (https://rustup.rs)"; exit 1; }
venv="$(bash scripts/python-env.sh)"
ORT_DYLIB_PATH="$(ls "$venv"/lib/python3*/site-packages/onnxruntime/capi/libonnxruntime.so.* | head -1)"
export ORT_DYLIB_PATH
cargo build --release --locked -p linematch-nodes
./target/release/linematch scan --object "${OBJECT:-gnome}" --out out/demo --force --refine models/linematchgan.onnx "$@"
echo "report: out/demo/report.md; meshes: out/demo/results/*/mesh.{ply,stl}"
