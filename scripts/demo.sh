#!/usr/bin/env bash
# The main job: a full-size scan of a built-in object on the simulator, matched
# with the paper's method and the spacetime method, reconstructed to meshes and
# measured against ground truth. Output lands in out/demo/ (see README.md).
set -euo pipefail
cd "$(dirname "$0")/.."
command -v cargo >/dev/null || { echo "cargo is required (https://rustup.rs)"; exit 1; }
cargo build --release --locked -p linematch-nodes
./target/release/linematch scan --object "${OBJECT:-gnome}" --out out/demo --force "$@"
echo "report: out/demo/report.md; meshes: out/demo/results/*/mesh.{ply,stl}"
