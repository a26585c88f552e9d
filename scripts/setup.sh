#!/usr/bin/env bash
# Prepares a fresh machine for building and testing cmps: a virtual environment in .venv with the
# Python tools of requirements-dev.txt (CMake for the bundled HDF5 among them). Idempotent.
# Source it (`. scripts/setup.sh`) to get .venv/bin on PATH and the shared cargo target dir.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
stamp="$venv/.requirements-installed"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
if [ ! -f "$stamp" ] || [ "$root/requirements-dev.txt" -nt "$stamp" ]; then
  "$venv/bin/python" -m pip install --quiet --upgrade pip
  "$venv/bin/python" -m pip install --quiet -r "$root/requirements-dev.txt"
  touch "$stamp"
fi
export PATH="$venv/bin:$PATH"
export VIRTUAL_ENV="$venv"
