#!/usr/bin/env bash
# The whole test suite, on a fresh machine: Rust unit, integration and validation tests (release,
# since the validations run real simulations), and the Python bindings installed into .venv with
# their pytest suite, which includes the VTK reader check of the output layout on the fixtures
# written by cmps-core's vtk_fixture example.
#
# Everything is compiled once, first. Every cargo command here selects the whole workspace with
# its dev-dependencies, and cmps-py asks for the features that brings (its Cargo.toml says which),
# so the examples, maturin's build of the bindings and the comparison (given $CMPS_BIN) reuse what
# `cargo test` compiled instead of compiling cmps-core and its dependencies again. The longest
# validations then run in a second lane beside all the rest: they take the core that linking,
# Python and one-thread runs leave idle. Each phase prints the seconds since the start.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
. "$root/scripts/setup.sh"
cd "$root"
target="$(cargo metadata --format-version 1 --no-deps | python -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')"
export CMPS_BIN="$target/release/cmps"
export CMPS_VTK_FIXTURE="$target/release/examples/vtk_fixture"

phase() { echo "== $1 (${SECONDS} s) =="; }

phase "build (release): every target and the examples"
cargo test --release --workspace --all-targets --no-run
# cargo test builds the examples as test harnesses; this links the vtk_fixture tool itself.
cargo build --release --workspace --examples

# The second lane: the slowest validations (together about half of the test time), each a few
# simulations at its case's resolution. Its own session, so that an early exit ends it (and its
# test binaries) with the script.
slow=(solitary_wave hydrostatic dam_break runup)
lane_log="$(mktemp)"
setsid cargo test --release --workspace "${slow[@]/#/--test=}" > "$lane_log" 2>&1 &
lane=$!
trap '[ -n "$lane" ] && kill -- -"$lane" 2>/dev/null; rm -f "$lane_log"' EXIT

phase "cargo test (release), all but ${slow[*]}"
others=($(cargo metadata --format-version 1 --no-deps | python -c '
import json, sys
slow = set(sys.argv[1:])
print(" ".join(sorted({t["name"] for p in json.load(sys.stdin)["packages"] for t in p["targets"]
                       if "test" in t["kind"] and t["name"] not in slow})))' "${slow[@]}"))
cargo test --release --workspace --lib --bins --examples --benches "${others[@]/#/--test=}"
cargo test --release --workspace --doc

# The MPI tests, where Open MPI and hypre are installed: cmps-core with its `mpi` feature (this
# compiles cmps-core once more, with rsmpi and hypre) and cmps-hypre with its `hypre` feature;
# each test starts mpirun itself. The `cmps` binary's run across ranks comes last, after the
# second lane: its MPI build replaces target/release/cmps, which the lane's tests run. CI sets
# CMPS_REQUIRE_MPI=1.
mpi_packages="libopenmpi-dev openmpi-bin libclang-dev libhypre-dev"
# What the two crates link against: libHYPRE.so (the -dev symlink) and libclang (rsmpi's bindgen).
# Files, not `ldconfig -p | grep -q`: grep's early exit kills ldconfig by SIGPIPE under pipefail.
have_library() {
  local dir
  for dir in /usr/lib/x86_64-linux-gnu /usr/lib/aarch64-linux-gnu /usr/lib64 /usr/lib /usr/local/lib /usr/lib/llvm-*/lib; do
    compgen -G "$dir/$1" > /dev/null && return 0
  done
  return 1
}
if command -v mpirun > /dev/null && command -v mpicc > /dev/null && have_library 'libHYPRE.so' && have_library 'libclang*.so*'; then
  phase "MPI: halo exchange, migration and the distributed step against one process, and hypre's PCG, under mpirun -np 1 to 3"
  cargo test --release -p cmps-core --features mpi --test mpi
  cargo test --release -p cmps-hypre --features hypre
  mpi_run=1
elif [ "${CMPS_REQUIRE_MPI:-0}" = 1 ]; then
  echo "CMPS_REQUIRE_MPI=1 but Open MPI or hypre is not installed (Debian: $mpi_packages)" >&2
  exit 1
else
  phase "MPI tests skipped: no mpirun, mpicc or libHYPRE (Debian: $mpi_packages)"
fi

# After the cargo commands: maturin's environment for pyo3 makes cargo rebuild pyo3 (and the
# bindings) once, and would again for a cargo command after it.
phase "Python bindings"
python -m pip install --quiet ./crates/cmps-py
python -c "import cmps; print('cmps', cmps.__version__)"
python -m pytest -q tests/python

phase "Side-by-side benchmark against SPlisHSPlasH, tiny size (runs, not timed)"
python benches/compare/compare.py --tiny

phase "cargo test (release): ${slow[*]} (the second lane)"
status=0
wait "$lane" || status=$?
lane=""
cat "$lane_log"
if [ -n "${mpi_run:-}" ]; then
  phase "MPI: mpirun -np 2 and 3 cmps run against one process, a checkpoint of two ranks resumed on three"
  cargo test --release -p cmps-cli --features mpi --test mpi_run
fi

phase "done"
exit "$status"
