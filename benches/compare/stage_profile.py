#!/usr/bin/env python3
"""Where a cmps run spends its time, stage by stage: samples the run with `perf record`
(DWARF call graphs, all threads) and attributes each sample to the innermost stage of the time
step (src/scheme/step.rs) found on its stack.

    python benches/compare/stage_profile.py -- target/release/cmps run cases/dam_break_2d.toml -q --end 0.05
    RAYON_NUM_THREADS=1 python benches/compare/stage_profile.py -- ...

Percentages are of all samples of the process (every thread, idle rayon workers spinning
included, which is the "rayon (waiting)" line), so with two threads they show how much of the
second core each stage keeps busy. Needs `perf` (Debian: linux-perf) and a build with line
tables (the workspace's release profile has them).
"""

import argparse
import collections
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

# (stage, substrings of a frame's symbol), innermost match wins; order matters only among
# patterns that can match the same frame.
STAGES = [
    ("PPE: IC(0) factorisation", ["Ic0::factor"]),
    ("PPE: IC(0) triangular solves", ["Ic0::solve_in_place"]),
    ("PPE: AMG set-up", ["Amg::factor"]),
    ("PPE: AMG cycle", ["Amg::cycle", "Amg::apply_in_place"]),
    ("PPE: Jacobi", ["Jacobi as faer", "Jacobi>::apply", "precond::Jacobi"]),
    ("PPE: SpMV", ["PpeMatrix::multiply"]),
    ("PPE: assembly", ["PressureSolver::assemble", "PpeMatrix::fill_columns", "regularise_closed_clusters"]),
    ("PPE: CG vector kernels (faer)", ["conjugate_gradient", "faer::", "pulp::", "gemm"]),
    ("PPE: other", ["PressureSolver::solve"]),
    ("neighbour lists", ["NeighbourList::rebuild", "for_each_near_sorted"]),
    ("cell grid", [("CellGrid", "::rebuild"), ("CellGrid", "::build")]),
    ("number density", ["operators::number_density"]),
    ("viscosity", ["Laplacian as", "StrainBased as", "Viscosity<"]),
    ("pressure gradient", ["Mps as", "Cmps as", "PressureGradient<"]),
    ("p̂ (eq 7)", ["minimum_pressure"]),
    ("dummy pressure", ["extrapolate_dummy_pressure"]),
    ("collision guard", ["collision_guard"]),
    ("PPE source", ["StandardSource"]),
    # Function names only: the step's return type, Result<&diagnostics::Diagnostics, _>, is in
    # the symbols of every frame that runs the step on the pool, and a bare "diagnostics::"
    # claimed every sample whose stack was cut off above its stage.
    ("diagnostics", [f"diagnostics::{f}" for f in ("mechanical_energy", "potential_energy", "fluid_sum", "momentum", "max_speed")]
     + ["Simulation<_>::measure", "DivergenceBounds"]),
    ("output", ["output::", "hdf5", "H5"]),
    ("step (other)", ["Simulation<_>::step", "step::Simulation"]),
]
# Only when no stage is on the stack: a rayon worker waiting for work.
WAITING = ("rayon (waiting)", ["rayon_core::"])


def matches(frame, pattern):
    """A string pattern is a substring; a tuple, substrings that must all be present."""
    return all(p in frame for p in pattern) if isinstance(pattern, tuple) else pattern in frame


def stage_of(stack):
    for frame in stack:  # innermost first
        for stage, patterns in STAGES:
            if any(matches(frame, p) for p in patterns):
                return stage
    if any(matches(frame, p) for frame in stack for p in WAITING[1]):
        return WAITING[0]
    return "other"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frequency", type=int, default=400, help="samples per second per thread (default 400)")
    parser.add_argument("command", nargs=argparse.REMAINDER, help="-- the command to profile")
    args = parser.parse_args()
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not command:
        parser.error("give the command after --")
    if not shutil.which("perf"):
        sys.exit("perf not found (Debian: apt-get install linux-perf)")
    with tempfile.TemporaryDirectory(prefix="cmps-perf-") as tmp:
        data = Path(tmp) / "perf.data"
        subprocess.run(["perf", "record", "-q", "-F", str(args.frequency), "--call-graph", "dwarf,65528", "-o", str(data), "--", *command], check=True)
        script = subprocess.run(["perf", "script", "-i", str(data), "-F", "comm,tid,ip,sym", "--inline"], capture_output=True, text=True, check=True).stdout
    counts = collections.Counter()
    stack, total = [], 0
    for line in script.splitlines() + [""]:
        if not line.strip():
            if stack:
                counts[stage_of(stack)] += 1
                total += 1
            stack = []
            continue
        if line.startswith((" ", "\t")):
            stack.append(line.strip())
    print(f"{total} samples of `{' '.join(command)}`\n")
    print(f"| {'stage':<32} | {'share':>6} |")
    print(f"|{'-' * 34}|{'-' * 8}|")
    for stage, count in counts.most_common():
        print(f"| {stage:<32} | {100 * count / total:5.1f} % |")


if __name__ == "__main__":
    main()
