#!/usr/bin/env bash
# Strong scaling of `cmps run` on this machine (docs/scaling.md): one case on one process with
# one thread, on one process with two threads, and on two MPI ranks of one thread each, each
# configuration run REPEAT times in turn (so that a slow spell of a shared machine falls on all of
# them); prints every wall time and the medians' ratios. Needs the binary built with MPI:
#
#   cargo build --release -p cmps-cli --features mpi
#   benches/scaling.sh [CASE] [--set KEY=VALUE …]
#
# CMPS_BIN names another binary; REPEAT (default 3) the runs per configuration.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cmps="${CMPS_BIN:-$root/target/release/cmps}"
case="${1:-$root/cases/dam_break_2d.toml}"
shift || true
overrides=("$@")
[ ${#overrides[@]} -eq 0 ] && overrides=(--set particles.spacing=0.002 --end 0.1)
repeat="${REPEAT:-3}"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1

# Seconds of wall time of one run of configuration $1.
run() {
  local start end
  start=$(date +%s.%N)
  case "$1" in
    "1 process, 1 thread") RAYON_NUM_THREADS=1 "$cmps" run "$case" "${overrides[@]}" --out "$out/run" --quiet ;;
    "1 process, 2 threads") RAYON_NUM_THREADS=2 "$cmps" run "$case" "${overrides[@]}" --out "$out/run" --quiet ;;
    "2 ranks, 1 thread each") mpirun -np 2 -x RAYON_NUM_THREADS=1 "$cmps" run "$case" "${overrides[@]}" --out "$out/run" --quiet ;;
  esac
  end=$(date +%s.%N)
  awk -v a="$start" -v b="$end" 'BEGIN {printf "%.2f\n", b - a}'
}

configurations=("1 process, 1 thread" "1 process, 2 threads" "2 ranks, 1 thread each")
declare -A times
for ((k = 0; k < repeat; k++)); do
  for c in "${configurations[@]}"; do
    t=$(run "$c")
    times[$c]+="$t "
    echo "$c: $t s"
  done
done
median() { tr ' ' '\n' | grep . | sort -g | awk '{a[NR] = $1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }
base=$(echo "${times["1 process, 1 thread"]}" | median)
echo "== medians of $repeat runs: $(basename "$case") ${overrides[*]} =="
for c in "${configurations[@]}"; do
  m=$(echo "${times[$c]}" | median)
  echo "$c: $m s, speed-up $(awk -v a="$base" -v b="$m" 'BEGIN {printf "%.2f", a / b}')"
done
