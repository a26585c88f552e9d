#!/usr/bin/env bash
# The solitary plunging breaker of section 6 with MPS, CMPS and CMPS-SBV: runs the case three
# times, plots the jet-tip trajectory and jet length (Figs. 5 and 6), the wave's height along the
# beach, and draws a snapshot montage at matched times (Figs. 3 and 4).
# Usage: bash scripts/breaker.sh [CASE] [OUT_DIR] [extra cmps run options, e.g. --set particles.spacing=0.015]
# The montage's times and window suit H0/h0 = 0.40 at its l0 = 0.0075 m; set BREAKER_TIMES=T1,T2,... and
# BREAKER_WINDOW=XMIN,XMAX,YMIN,YMAX for others (0.30 at its l0 = 0.0075 m: 4.92,5.0,5.06,5.12,5.2
# and 6.75,7.55,0.27,0.39).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
. "$root/scripts/setup.sh"
cd "$root"
case="${1:-cases/solitary_plunging_040.toml}"
out="${2:-out/breaker}"
shift $(( $# > 2 ? 2 : $# ))
cargo build --release -q -p cmps-cli
bin="$(cargo metadata --format-version 1 --no-deps | python -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')/release/cmps"
"$bin" run "$case" --out "$out/mps" --set method.pressure_gradient=mps "$@"
"$bin" run "$case" --out "$out/cmps" --set method.pressure_gradient=cmps "$@"
"$bin" run "$case" --out "$out/cmps-sbv" --set method.pressure_gradient=cmps --set method.viscosity=strain-based "$@"
runs=(MPS="$out/mps" CMPS="$out/cmps" CMPS-SBV="$out/cmps-sbv")
python scripts/plot_breaking.py -o "$out/jet.png" --slope 0.0667 "${runs[@]}"
for run in mps cmps cmps-sbv; do
  "$bin" gauges "$out/$run" --at 1.5,2.5,3,4,5,5.5,6,6.25,6.5,6.75,7,7.25
done
python scripts/plot_shoaling.py -o "$out/shoaling.png" --beach 3.0,0.0667 "${runs[@]}"
"$bin" render --grid "$out/mps,$out/cmps,$out/cmps-sbv" --labels MPS,CMPS,CMPS-SBV \
  --times "${BREAKER_TIMES:-4.38,4.5,4.6,4.68,4.76}" --color speed --window "${BREAKER_WINDOW:-6.65,7.55,0.27,0.43}" -o "$out/montage.png"
