#!/usr/bin/env python3
"""The performance table of the criterion benches (benches/*.rs).

    cargo bench -p cmps-validation            # CMPS_BENCH_LARGE=1 adds 3·10⁵ and 10⁶ particles
                                              # (2D) and 10⁶ (3D)
    python scripts/bench_table.py             # reads <target>/criterion/, runs two short cases

Reads criterion's medians (<target>/criterion/<group>/<bench>/<N>/new/estimates.json) and the
benches' side files (<target>/criterion/cmps-meta/*.json: particle, unknown, non-zero and pair
counts, CG iterations), and prints: the STREAM triad bandwidth of this machine; neighbour
search and SpMV throughput against it; assembly and CG solve times per preconditioner; the full
time step per particle and in particle-steps per second, with the 1 → 2 thread speed-up, of the
2D dam break and of the 3D SPHERIC Test 2. Then, unless --no-run, it runs the dam break for 0.05 s at ≈ 10⁴ particles with each preconditioner
and prints the CG iterations per step from its diagnostics.csv.

Bytes are counted as the minimum traffic of each kernel (every array read or written once), so
"% of triad" says how close a kernel is to being memory-bound.
"""

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# Bytes per stored matrix entry (f64 value + u32 row index) and per unknown (x read, y written,
# column start and the 12-byte column record) in the SpMV of crates/cmps-core/src/scheme/ppe/matrix.rs.
SPMV_BYTES_PER_NONZERO = 8 + 4
SPMV_BYTES_PER_ROW = 8 + 8 + 8 + 12
# Neighbour list: each pair's index written (8 B); per particle, its position read in both
# passes (2 × 16 B), its offset written (8 B) and the sorted position copy (16 B) of the grid.
LIST_BYTES_PER_PAIR = 8
LIST_BYTES_PER_PARTICLE = 2 * 16 + 8 + 16
# Grid: position read (16 B), cell index written and read (8 + 8 B), order written (8 B),
# sorted position written (16 B).
GRID_BYTES_PER_PARTICLE = 16 + 16 + 8 + 16
# Spacing of the dam break (cases/dam_break_2d.toml) with ≈ 10⁴ particles (benches/common).
SHORT_RUN_SPACING = 0.0024
SHORT_RUN_END = 0.05


def target_dir():
    if "CARGO_TARGET_DIR" in os.environ:
        return Path(os.environ["CARGO_TARGET_DIR"])
    out = subprocess.run(["cargo", "metadata", "--format-version", "1", "--no-deps"], cwd=ROOT, check=True, capture_output=True, text=True).stdout
    return Path(json.loads(out)["target_directory"])


class Results:
    def __init__(self, criterion):
        self.criterion = criterion

    def seconds(self, group, bench, value):
        """Median time of one iteration [s], or None if that bench has not run."""
        path = self.criterion / group / bench / str(value) / "new" / "estimates.json"
        if not path.exists():
            return None
        return json.loads(path.read_text())["median"]["point_estimate"] * 1e-9

    def timed(self, group, bench, value, meta, single_key):
        """(seconds, marker): criterion's median, else the benches' single timing ('*')."""
        t = self.seconds(group, bench, value)
        if t is not None:
            return t, ""
        if meta and single_key in meta:
            return meta[single_key], "*"
        return None, ""

    def meta(self, name):
        path = self.criterion / "cmps-meta" / f"{name}.json"
        return json.loads(path.read_text()) if path.exists() else None

    def sizes(self, prefix):
        found = []
        for p in (self.criterion / "cmps-meta").glob(f"{prefix}_*.json"):
            tail = p.stem[len(prefix) + 1:]
            if tail.isdigit():
                found.append(int(tail))
        return sorted(found)


def fmt_time(t):
    if t is None:
        return "—"
    if t >= 1:
        return f"{t:.3f} s"
    if t >= 1e-3:
        return f"{t * 1e3:.2f} ms"
    return f"{t * 1e6:.1f} µs"


def table(title, header, rows):
    print(f"\n## {title}\n")
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows)] if rows else [len(h) for h in header]
    print("| " + " | ".join(h.ljust(w) for h, w in zip(header, widths)) + " |")
    print("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    for row in rows:
        print("| " + " | ".join(str(x).ljust(w) for x, w in zip(row, widths)) + " |")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--no-run", action="store_true", help="skip the short dam-break runs")
    args = parser.parse_args()
    results = Results(target_dir() / "criterion")
    if not (results.criterion / "cmps-meta").exists():
        sys.exit(f"no bench results in {results.criterion}: run `cargo bench -p cmps-validation` first")

    # Memory bandwidth.
    stream = results.meta("stream")
    triad = {}
    rows = []
    for threads in ("t1", "all"):
        t = results.seconds("stream", "triad", threads)
        if t and stream:
            triad[threads] = stream["elements"] * stream["bytes_per_element"] / t
            rows.append([threads if threads == "t1" else f"all ({stream['threads']})", fmt_time(t), f"{triad[threads] / 1e9:.2f}"])
    table("Memory bandwidth (STREAM triad a = b + s·c, 3 × 128 MiB)", ["threads", "time", "GB/s"], rows)
    bandwidth = triad.get("all")

    def share(bytes_per_second):
        return f"{100 * bytes_per_second / bandwidth:.0f} %" if bandwidth else "—"

    # Neighbour search.
    rows = []
    for n in results.sizes("neighbour"):
        m = results.meta(f"neighbour_{n}")
        grid = results.seconds("neighbour", "grid", n)
        lst = results.seconds("neighbour", "list", n)
        if grid is None or lst is None:
            continue
        particles, pairs = m["particles"], m["pairs"]
        list_bytes = pairs * LIST_BYTES_PER_PAIR + particles * LIST_BYTES_PER_PARTICLE
        rows.append([particles, pairs, fmt_time(grid), f"{grid / particles * 1e9:.1f}", share(particles * GRID_BYTES_PER_PARTICLE / grid),
                     fmt_time(lst), f"{lst / particles * 1e9:.1f}", f"{pairs / lst / 1e6:.1f}", share(list_bytes / lst)])
    for n in (1000, 4000):
        brute = results.seconds("neighbour_small", "brute_force", n)
        cell = results.seconds("neighbour_small", "grid_and_list", n)
        if brute and cell:
            rows.append([f"~{n}", "", "", "", "", f"brute force {fmt_time(brute)}", "", "", f"grid+list {brute / cell:.0f}× faster"])
    table("Neighbour search (dam break, cut-off 3.1 l0)",
          ["particles", "pairs", "grid", "ns/particle", "grid % triad", "list", "ns/particle", "Mpairs/s", "list % triad"], rows)

    # Pressure solve.
    rows = []
    for n in results.sizes("pressure"):
        m = results.meta(f"pressure_{n}")
        unknowns, nnz = m["unknowns"], m["nonzeros"]
        assemble = results.seconds("pressure", "assemble", n)
        spmv = results.seconds("pressure", "spmv", n)
        spmv_bytes = nnz * SPMV_BYTES_PER_NONZERO + unknowns * SPMV_BYTES_PER_ROW
        row = [m["particles"], unknowns, nnz, fmt_time(assemble), fmt_time(spmv), f"{spmv_bytes / spmv / 1e9:.2f}" if spmv else "—",
               share(spmv_bytes / spmv) if spmv else "—"]
        for start in ("cold", "warm"):
            t, mark = results.timed("pressure", f"v0_assemble_and_solve_{start}_jacobi", n, m, f"single_seconds_v0_{start}")
            it = m.get(f"iterations_v0_{start}")
            row.append(f"{fmt_time(t)}{mark} / {it} it" if it else "—")
        for pc in ("jacobi", "ic0", "amg"):
            for start in ("cold", "warm"):
                t, mark = results.timed("pressure", f"solve_{start}_{pc}", n, m, f"single_seconds_{pc}_{start}")
                it = m.get(f"iterations_{pc}_{start}")
                row.append(f"{fmt_time(t)}{mark} / {it} it" + (f" ({t / it * 1e3:.2f} ms/it)" if t and it else ""))
        rows.append(row)
    table("Pressure Poisson equation (dam break after 5 steps, tolerance 1e-9)",
          ["particles", "unknowns", "non-zeros", "assemble", "SpMV", "SpMV GB/s", "SpMV % triad",
           "before: v0 cold", "before: v0 warm", "Jacobi cold", "Jacobi warm", "IC(0) cold", "IC(0) warm", "AMG cold", "AMG warm"], rows)
    print("\nv0 = the first version (triplet assembly, faer's sequential SpMV, Jacobi), assembly included;"
          " the other solve columns exclude assembly (see the assemble column).")

    # Full time step, 2D and 3D.
    for group, scene in (("step", "the dam break (2D)"), ("step3d", "SPHERIC Test 2 (3D)")):
        rows = []
        for method in ("mps", "cmps"):
            for n in results.sizes(f"{group}_{method}"):
                m = results.meta(f"{group}_{method}_{n}")
                t1, mark = results.timed(f"{group}_{method}", "t1", n, m, "single_seconds_t1")
                t2, _ = results.timed(f"{group}_{method}", "t2", n, m, "single_seconds_t2")
                particles = m["particles"]
                cells = [method.upper() + mark, particles, m["fluid_particles"]]
                for t in (t1, t2):
                    cells += [fmt_time(t), f"{t / particles * 1e6:.2f}" if t else "—", f"{particles / t:.3e}" if t else "—"]
                cells += [f"{t1 / t2:.2f}×" if t1 and t2 else "—", m["cg_iterations_per_step"]]
                rows.append(cells)
        if not rows:
            continue
        print("\n(*: timed once by the bench, not by criterion: sizes above 1.5·10⁵ particles)")
        table(f"One time step of {scene} (AMG)",
              ["method", "particles", "fluid", "1 thread", "µs/particle", "particle-steps/s", "2 threads", "µs/particle", "particle-steps/s",
               "speed-up", "CG it/step"], rows)

    if args.no_run:
        return
    binary = target_dir() / "release" / "cmps"
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "cmps-cli"], cwd=ROOT, check=True)
    rows = []
    with tempfile.TemporaryDirectory(prefix="cmps-bench-table-") as tmp:
        for pc in ("jacobi", "ic0", "amg"):
            out = Path(tmp) / pc
            subprocess.run([str(binary), "run", str(ROOT / "cases/dam_break_2d.toml"), "-q", "--out", str(out), "--end", str(SHORT_RUN_END),
                            "--set", f"particles.spacing={SHORT_RUN_SPACING}", "--set", f'solver.preconditioner="{pc}"'], check=True)
            with open(out / "diagnostics.csv") as f:
                steps = list(csv.DictReader(f))[1:]
            iterations = [int(r["cg_iterations"]) for r in steps]
            seconds = sum(float(r["wall_seconds"]) for r in steps)
            rows.append([pc, len(steps), f"{sum(iterations) / len(iterations):.1f}", min(iterations), max(iterations), fmt_time(seconds / len(steps))])
    table(f"CG iterations per step, dam break at l0 = {SHORT_RUN_SPACING} m for {SHORT_RUN_END} s (diagnostics.csv)",
          ["preconditioner", "steps", "mean", "min", "max", "wall/step"], rows)


if __name__ == "__main__":
    main()
