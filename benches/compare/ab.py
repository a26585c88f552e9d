#!/usr/bin/env python3
"""A/B timing of two cmps builds (or two sets of overrides) on one case, in one invocation: the
variants run one after the other, alternated over several rounds, so that what else the machine
is doing falls on both alike. Prints, per variant, the steps, the loop time (the sum of
diagnostics.csv's wall_seconds), the CPU seconds of the process (getrusage), the CG iterations
per step, and the ratios to the first variant; and whether the variants' diagnostics agree bit
for bit (every column but wall_seconds), which says whether a change is a pure speed-up.

    python benches/compare/ab.py CASE --variant old=/path/to/cmps --variant new=target/release/cmps \\
        [--variant NAME=BIN:KEY=VALUE,KEY=VALUE] [--end 0.1] [--rounds 3] [--threads 1]

A variant is NAME=BIN, optionally followed by `:` and comma-separated `--set` overrides.
"""
import argparse
import csv
import os
import resource
import subprocess
import sys
import tempfile
from pathlib import Path


def parse_variant(parser, text):
    name, sep, rest = text.partition("=")
    if not sep or not name:
        parser.error(f"--variant {text!r}: expected NAME=BIN[:KEY=VALUE,...]")
    binary, _, sets = rest.partition(":")
    if not Path(binary).is_file():
        parser.error(f"--variant {name}: {binary} is not a file")
    return name, binary, [s for s in sets.split(",") if s]


def run(binary, case, sets, end, threads, out):
    """One run; returns (rows of diagnostics.csv, CPU seconds of the child)."""
    args = [binary, "run", str(case), "--out", str(out), "--end", str(end), "-q"]
    for s in sets:
        args += ["--set", s]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    result = subprocess.run(args, env={**os.environ, "RAYON_NUM_THREADS": str(threads)}, capture_output=True, text=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if result.returncode != 0:
        sys.exit(f"{' '.join(args)} failed ({result.returncode}):\n{result.stderr}")
    with open(out / "diagnostics.csv") as f:
        rows = list(csv.DictReader(f))
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return rows, cpu


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("case", type=Path)
    parser.add_argument("--variant", action="append", required=True, help="NAME=BIN[:KEY=VALUE,...] (two or more)")
    parser.add_argument("--end", type=float, default=0.1, help="simulated time [s] (default 0.1)")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    variants = [parse_variant(parser, v) for v in args.variant]
    if len(variants) < 2:
        parser.error("give at least two --variant")
    if not args.case.is_file():
        parser.error(f"{args.case} is not a file")
    totals = {name: {"loop": [], "cpu": [], "steps": 0, "cg": 0.0, "rows": None} for name, _, _ in variants}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            for name, binary, sets in variants:
                rows, cpu = run(binary, args.case, sets, args.end, args.threads, Path(tmp) / f"{name}-{r}")
                t = totals[name]
                t["loop"].append(sum(float(row["wall_seconds"]) for row in rows))
                t["cpu"].append(cpu)
                t["steps"] = len(rows)
                t["cg"] = sum(float(row["cg_iterations"]) for row in rows) / len(rows)
                t["rows"] = [{k: v for k, v in row.items() if k != "wall_seconds"} for row in rows]
                print(f"round {r + 1}, {name}: loop {t['loop'][-1]:.2f} s, CPU {cpu:.2f} s", flush=True)
    first = variants[0][0]
    base = totals[first]
    mean = lambda xs: sum(xs) / len(xs)
    print(f"\n{args.case.name} to t = {args.end} s, {args.threads} thread(s), {args.rounds} rounds (means)")
    print("| variant | steps | CG it/step | loop [s] | CPU [s] | loop ratio | CPU ratio | diagnostics |")
    print("|---|---|---|---|---|---|---|---|")
    for name, _, _ in variants:
        t = totals[name]
        same = "identical" if t["rows"] == base["rows"] else "differ"
        print(f"| {name} | {t['steps']} | {t['cg']:.2f} | {mean(t['loop']):.2f} | {mean(t['cpu']):.2f} | "
              f"{mean(t['loop']) / mean(base['loop']):.3f} | {mean(t['cpu']) / mean(base['cpu']):.3f} | "
              f"{'—' if name == first else same} |")


if __name__ == "__main__":
    main()
