#!/usr/bin/env bash
# The whole test suite, on a fresh machine: Rust unit, integration and validation tests (release,
# since the validations run real simulations), and the Python bindings installed into .venv with
# their pytest suite, which includes the VTK reader check of the output layout on the fixtures
# written by cmps-core's vtk_fixture example.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
. "$root/scripts/setup.sh"
cd "$root"
target="$(cargo metadata --format-version 1 --no-deps | python -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')"
export CMPS_BIN="$target/release/cmps"
export CMPS_VTK_FIXTURE="$target/release/examples/vtk_fixture"

echo "== cargo test (release) =="
cargo test --release --workspace --all-targets
cargo test --release --workspace --doc
# cargo test builds the examples as test harnesses; this links the vtk_fixture tool itself, with
# the same features, so nothing else is compiled again.
cargo build --release --workspace --examples

echo "== Python bindings =="
python -m pip install --quiet ./crates/cmps-py
python -c "import cmps; print('cmps', cmps.__version__)"
python -m pytest -q tests/python

echo "== Side-by-side benchmark against SPlisHSPlasH, tiny size (runs, not timed) =="
python benches/compare/compare.py --tiny
