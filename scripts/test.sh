#!/usr/bin/env bash
# Runs every test of the project. Installs what the tests need first: the cached
# Python environment (PyTorch, ONNX Runtime, OpenEXR, pytest; scripts/python-env.sh)
# whose onnxruntime wheel provides libonnxruntime.so for the Rust refinement.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v cargo >/dev/null || { echo "cargo is required (https://rustup.rs)"; exit 1; }
venv="$(bash scripts/python-env.sh)"
ORT_DYLIB_PATH="$(ls "$venv"/lib/python3*/site-packages/onnxruntime/capi/libonnxruntime.so.* | head -1)"
export ORT_DYLIB_PATH LINEMATCH_PYTHON="$venv/bin/python"
cargo test --workspace --locked
(cd training && "$venv/bin/python" -m pytest -q)
