#!/usr/bin/env bash
# SPC over a small run (issue 18): 12 stepped blocks scanned at scale 0.25
# (spacetime matching, noise seeds 1-12), parts 5 and 9 with a dent (0.3 and
# 0.5 mm deep, radius 10 mm), each inspected at +-0.2 mm (the scale-0.25 band of
# docs/inspect.md) into one SQLite database, then `linematch spc`.
# Usage: bash scripts/spc_demo.sh [OUT]   (default out/spc_demo; about 4 min on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-out/spc_demo}"
bin="${LINEMATCH:-target/release/linematch}"
[ -x "$bin" ] || cargo build --release -p linematch-nodes --bin linematch
rm -rf "$out"
mkdir -p "$out/scans" "$out/inspections"
cad=config/parts/stepped_block.stl
for i in $(seq 1 12); do
  defect=()
  [ "$i" = 5 ] && defect=(--defect dent:centre_mm=15,20,30,radius_mm=10,depth_mm=0.3)
  [ "$i" = 9 ] && defect=(--defect dent:centre_mm=15,20,30,radius_mm=10,depth_mm=0.5)
  id=$(printf part_%02d "$i")
  "$bin" scan --mesh "$cad" --mesh-scale 0.001 --scale 0.25 --pose 0,0,0.7,25,150,0 \
    --method spacetime --seed "$i" "${defect[@]}" --out "$out/scans/$id" >/dev/null 2>&1
  "$bin" inspect --scan "$out/scans/$id" --reference "$cad" --reference-scale 0.001 \
    --tolerance 0.2 --part-id "$id" --run demo --out "$out/inspections/$id" 2>/dev/null | sed -n 1p
done
"$bin" spc --db "$out/inspections/results.sqlite" --run demo --out "$out/spc"
