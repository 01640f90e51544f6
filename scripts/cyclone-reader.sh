#!/usr/bin/env bash
# Issue 19 benchmark: what an independent reliable reader (Cyclone DDS, as
# `ros2 topic echo` or RViz on rmw_cyclonedds would be) gets from the full-size
# demo scan through `scanner_container`. Runs the scan N times, each with
# tests/interop/subscriber.py as an outside reader (the capture waits for its
# scan_events reader), then prints per run the products it got (flow/rough,
# flow/refined, points, mesh) and the frames per camera.
#
#   bash scripts/cyclone-reader.sh [RUNS] [OUT]      (defaults: 3, /tmp/cyclone-reader)
#
# Needs the release build (cargo build --release -p linematch-nodes) and the
# interop venv (bash scripts/python-env.sh tests/interop/requirements.txt).
# CPU-bound: run it on an otherwise idle machine.
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-3}
out=${2:-/tmp/cyclone-reader}
bin=./target/release/linematch
[ -x "$bin" ] || { echo "no $bin: cargo build --release -p linematch-nodes first" >&2; exit 2; }
py="$(bash scripts/python-env.sh tests/interop/requirements.txt)/bin/python"
export ORT_DYLIB_PATH="${ORT_DYLIB_PATH:-$(ls "$(bash scripts/python-env.sh)"/lib/python3*/site-packages/onnxruntime/capi/libonnxruntime.so.* | head -1)}"
mkdir -p "$out"
echo "rmem_max $(cat /proc/sys/net/core/rmem_max) bytes; $(nproc) cores; $runs runs into $out"
for i in $(seq 1 "$runs"); do
  d="$out/run$i"
  rm -rf "$d"; mkdir -p "$d"
  dom=$((150 + i % 50))
  # The peer reads until stdin closes, then drains until it has every product (at most 60 s).
  mkfifo "$d/stdin"
  ROS_DOMAIN_ID=$dom "$py" tests/interop/subscriber.py --out "$d/received.json" --timeout 600 \
    --until flow/rough,flow/refined,points,mesh --gate-on flow/rough,flow/refined,points,mesh \
    --drain 1 --drain-max 60 < "$d/stdin" > "$d/peer.log" 2>&1 &
  peer=$!
  exec 3> "$d/stdin"
  start=$(date +%s.%N)
  set +e
  ROS_DOMAIN_ID=$dom timeout 600 "$bin" launch config/launch/container.yaml \
    -p stereo_capture.wait_for_subscribers:=3 -p scanner_container.record:="$d/inside.mcap" \
    -p mesh_publisher.output_dir:="$d" -p stereo_capture.output_dir:="$d/samples" \
    > "$d/launch.log" 2>&1
  rc=$?
  exec 3>&-
  wait "$peer"
  prc=$?
  set -e
  end=$(date +%s.%N)
  python3 - "$d" "$rc" "$prc" "$start" "$end" <<'PY'
import json, sys
d, rc, prc, t0, t1 = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5])
try:
    r = json.load(open(f"{d}/received.json"))
except Exception as e:
    print(f"{d}: exit {rc}, peer exit {prc}: no result ({e})"); sys.exit(0)
t = r["topics"]
get = lambda k: t.get(f"/scanner/{k}", {}).get("count", 0)
products = ["flow/rough", "flow/refined", "points", "mesh"]
got = sum(1 for k in products if get(k) > 0)
print(f"{d}: exit {rc}, {t1 - t0:.0f} s; Cyclone products {got}/4 "
      + " ".join(f"{k}={get(k)}" for k in products)
      + f"; frames L/R {get('left/image_raw')}/{get('right/image_raw')} of 640"
      + f"; frame_info {get('frame_info')}; peer stopped by: {r.get('stopped_by')}")
PY
done
