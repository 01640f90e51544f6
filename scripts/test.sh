#!/usr/bin/env bash
# Runs every test of the project. Installs what the tests need first.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v cargo >/dev/null || { echo "cargo is required (https://rustup.rs)"; exit 1; }
cargo test --workspace --locked
