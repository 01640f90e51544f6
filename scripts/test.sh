#!/usr/bin/env bash
# Runs every test of the project. Installs what the tests need first: the cached
# Python environment (PyTorch, ONNX Runtime, OpenEXR, pytest; scripts/python-env.sh)
# whose onnxruntime wheel provides libonnxruntime.so for the Rust refinement, and
# the small interop venv (Cyclone DDS's Python binding, tests/interop/requirements.txt)
# whose Python the Cyclone DDS interop tests (nodes/tests/interop_cyclonedds.rs) run,
# and the peers venv (tests/peers/requirements.txt: rosbags, mcap-ros2-support,
# rerun-sdk) whose Python the bag readers and the .rrd check run. Every bag in bags/
# is replayed through the nodes (nodes/tests/bags.rs).
set -euo pipefail
cd "$(dirname "$0")/.."
command -v cargo >/dev/null || { echo "cargo is required (https://rustup.rs)"; exit 1; }
# System packages the tests use, from Debian's registry when missing: headless
# Chromium renders the inspection report (nodes/tests/inspect_report.rs); the
# results database test starts a PostgreSQL server (nodes/tests/results_db.rs).
need=()
command -v chromium >/dev/null || need+=(chromium)
compgen -G "/usr/lib/postgresql/*/bin/initdb" >/dev/null || need+=(postgresql)
if [ ${#need[@]} -gt 0 ]; then
  command -v apt-get >/dev/null || { echo "the tests need ${need[*]} (Debian packages): install them and rerun"; exit 1; }
  sudo=""; [ "$(id -u)" -eq 0 ] || sudo="sudo"
  echo "installing ${need[*]} (apt-get)"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${need[@]}" >/dev/null
fi
venv="$(bash scripts/python-env.sh)"
ORT_DYLIB_PATH="$(ls "$venv"/lib/python3*/site-packages/onnxruntime/capi/libonnxruntime.so.* | head -1)"
interop="$(bash scripts/python-env.sh tests/interop/requirements.txt)"
peers="$(bash scripts/python-env.sh tests/peers/requirements.txt)"
export ORT_DYLIB_PATH LINEMATCH_PYTHON="$venv/bin/python" LINEMATCH_INTEROP_PYTHON="$interop/bin/python" LINEMATCH_PEERS_PYTHON="$peers/bin/python"
rm -f target/tmp/bag-replay-times.txt
# A CI run builds once from clean: incremental state would only take disk.
[ -n "${CI:-}" ] && export CARGO_INCREMENTAL=0
echo "disk before the build: $(df -h --output=avail . | tail -1 | tr -d ' ') free"
cargo test --workspace --locked
# The bag replays' wall times (a benchmark figure the replay test writes; printed, not asserted).
[ -f target/tmp/bag-replay-times.txt ] && { echo "bag replays through the nodes over DDS:"; cat target/tmp/bag-replay-times.txt; }
(cd training && "$venv/bin/python" -m pytest -q)
