#!/usr/bin/env bash
# Creates (once) and prints the path of the cached Python virtual environment that
# training/requirements.txt describes. The venv lives outside the clone, under
# ${LINEMATCH_CACHE:-$HOME/.cache/linematch}/venv-<hash of requirements.txt>, so a
# second run is instant and a change of requirements makes a fresh one.
# Usage: VENV=$(bash scripts/python-env.sh)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
req="$root/training/requirements.txt"
cache="${LINEMATCH_CACHE:-$HOME/.cache/linematch}"
hash="$( (cat "$req"; python3 --version 2>&1) | sha256sum | cut -c1-16)"
venv="$cache/venv-$hash"
mkdir -p "$cache"
# One installer at a time (several test jobs may ask at once).
exec 9>"$cache/.venv.lock"
flock 9
if [ ! -f "$venv/.complete" ]; then
  echo "python-env: creating $venv (PyTorch and friends from PyPI; a few minutes once)" >&2
  rm -rf "$venv"
  mkdir -p "$cache"
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check -r "$req" >&2
  touch "$venv/.complete"
fi
echo "$venv"
