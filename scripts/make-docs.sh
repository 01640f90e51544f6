#!/usr/bin/env bash
# Regenerates the pictures in docs/ with the CLI.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --locked -p linematch-nodes
tmp=$(mktemp -d)
./target/release/linematch sim --object bust --frames --out "$tmp/bust"
cp "$tmp/bust/frames/left_0320.png" docs/bust_line_left.png
cp "$tmp/bust/frames/right_0320.png" docs/bust_line_right.png
cp "$tmp/bust/S_l.png" docs/bust_texture_left.png
cp "$tmp/bust/S_r.png" docs/bust_texture_right.png
./target/release/linematch scan --object gnome --out "$tmp/gnome"
for m in paper spacetime; do
  for p in flow epe sd; do cp "$tmp/gnome/results/$m/$p.png" "docs/gnome_${m}_$p.png"; done
done
cp "$tmp/gnome/report.md" docs/gnome_report.md
rm -rf "$tmp"
