#!/usr/bin/env bash
# Creates (once) and prints the path of the cached Python virtual environment that a
# requirements file describes: training/requirements.txt by default, or the file
# given (e.g. tests/interop/requirements.txt, relative to the repository root or
# absolute). The venv lives outside the clone, under
# ${LINEMATCH_CACHE:-$HOME/.cache/linematch}/venv-<hash of the requirements file>, so a
# second run is instant and a change of requirements makes a fresh one.
# Usage: VENV=$(bash scripts/python-env.sh [REQUIREMENTS])
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
req="${1:-training/requirements.txt}"
case "$req" in /*) ;; *) req="$root/$req" ;; esac
[ -f "$req" ] || { echo "python-env: no requirements file $req" >&2; exit 1; }
cache="${LINEMATCH_CACHE:-$HOME/.cache/linematch}"
hash="$( (cat "$req"; python3 --version 2>&1) | sha256sum | cut -c1-16)"
venv="$cache/venv-$hash"
mkdir -p "$cache"
# One installer at a time (several test jobs may ask at once).
exec 9>"$cache/.venv.lock"
flock 9
if [ ! -f "$venv/.complete" ]; then
  echo "python-env: creating $venv from ${req#"$root"/} (a few minutes once for the training one: PyTorch and friends)" >&2
  rm -rf "$venv"
  mkdir -p "$cache"
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check -r "$req" >&2
  touch "$venv/.complete"
fi
echo "$venv"
