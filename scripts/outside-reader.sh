#!/usr/bin/env bash
# Issue 19 benchmark: what an outside reader of the container gets. Runs the
# full-size demo scan through `scanner_container` N times, each with an outside
# `bag_recorder` process (`linematch launch … --record`) beside the container's
# in-process one, then prints per run what each bag holds: the five products
# (flow/rough, flow/refined, points, mesh, mesh_marker), raw frames per camera,
# camera_info and frame_info, and what the outside recorder said it missed.
#
#   bash scripts/outside-reader.sh [RUNS] [OUT]       (defaults: 3, /tmp/outside-reader)
#
# Needs the release build (cargo build --release -p linematch-nodes). CPU-bound:
# run it on an otherwise idle machine.
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-3}
out=${2:-/tmp/outside-reader}
bin=./target/release/linematch
[ -x "$bin" ] || { echo "no $bin: cargo build --release -p linematch-nodes first" >&2; exit 2; }
mkdir -p "$out"
echo "rmem_max $(cat /proc/sys/net/core/rmem_max) bytes; $(nproc) cores; $runs runs into $out"
for i in $(seq 1 "$runs"); do
  d="$out/run$i"
  rm -rf "$d"; mkdir -p "$d"
  start=$(date +%s.%N)
  set +e
  timeout 600 "$bin" launch config/launch/container.yaml --record="$d/outside.mcap" \
    -p scanner_container.record:="$d/inside.mcap" \
    -p mesh_publisher.output_dir:="$d" -p stereo_capture.output_dir:="$d/samples" \
    > "$d/launch.log" 2>&1
  rc=$?
  set -e
  end=$(date +%s.%N)
  for b in inside outside; do
    [ -f "$d/$b.mcap" ] && "$bin" bag info --json "$d/$b.mcap" > "$d/$b.json" || echo '{}' > "$d/$b.json"
  done
  python3 - "$d" "$rc" "$start" "$end" <<'PY'
import json, sys
d, rc, t0, t1 = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
def counts(name):
    j = json.load(open(f"{d}/{name}.json"))
    return {t["topic"]: t["count"] for t in j.get("topics", [])}
products = ["flow/rough", "flow/refined", "points", "mesh", "mesh_marker"]
others = ["left/image_raw", "right/image_raw", "left/camera_info", "right/camera_info", "frame_info"]
row = {}
for name in ("inside", "outside"):
    c = counts(name)
    get = lambda k: c.get(f"/scanner/{k}", 0)
    row[name] = {k: get(k) for k in products + others}
missing = [l.strip() for l in open(f"{d}/launch.log", errors="replace") if "misses products" in l or "misses frames" in l]
gave_up = [l.strip() for l in open(f"{d}/launch.log", errors="replace") if "not acknowledged by every subscriber" in l]
o, i = row["outside"], row["inside"]
got = sum(1 for k in products if o[k] > 0)
print(f"{d}: exit {rc}, {t1 - t0:.0f} s; outside products {got}/5 "
      + " ".join(f"{k}={o[k]}" for k in products)
      + "; frames L/R " + f"{o['left/image_raw']}/{o['right/image_raw']} of {i['left/image_raw']}/{i['right/image_raw']}"
      + f"; camera_info L/R {o['left/camera_info']}/{o['right/camera_info']} of {i['left/camera_info']}/{i['right/camera_info']}"
      + f"; frame_info {o['frame_info']} of {i['frame_info']}"
      + f"; inside products {sum(1 for k in products if i[k] > 0)}/5")
for l in missing + gave_up:
    print("    " + l[:200])
PY
done
