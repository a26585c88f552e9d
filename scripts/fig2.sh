#!/usr/bin/env bash
# Reproduces Fig. 2 of the paper: the elliptical drop with MPS and with CMPS, on a lattice
# offset against the drop's centre (a symmetric lattice hides MPS's momentum error), and the
# plot of |G(t)| and |H(t) - H(0)|. Usage: bash scripts/fig2.sh [OUT_DIR] (default out/fig2).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
. "$root/scripts/setup.sh"
cd "$root"
out="${1:-out/fig2}"
cargo build --release -q -p cmps-cli
bin="$(cargo metadata --format-version 1 --no-deps | python -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')/release/cmps"
for method in mps cmps; do
  "$bin" run "cases/elliptical_drop_$method.toml" --out "$out/$method" --set 'fluid.region.0.lattice_offset=[0.31, 0.17]' --quiet
done
python scripts/plot_momentum.py -o "$out/elliptical_drop_momentum.png" MPS="$out/mps" CMPS="$out/cmps"
