#!/usr/bin/env python3
"""Side-by-side race on one machine, in one invocation: SPlisHSPlasH (DFSPH, its 2D dam break
DamBreakModel_2D.json) against cmps (MPS and CMPS) on a dam break of the same geometry — a
1.5 m × 1.5 m water column in the corner of a 4 m × 4 m tank, particle radius 0.005 m (cmps
spacing 0.01 m), 1 s simulated — on one thread and on two. Prints wall time of the time loop,
steps, particle-steps per second, and the ratios cmps / SPlisHSPlasH.

    python benches/compare/compare.py            # the full race (≈ 1 h on two cores)
    python benches/compare/compare.py --tiny     # coarse and short: what CI runs

SPlisHSPlasH comes from PyPI (`pysplishsplash`, installed on first use into
~/.cache/cmps-compare/venv). If it cannot be installed or imported, the script says why and
runs the cmps half alone: the exit status is non-zero only if a cmps run fails.

What is timed: cmps, the sum of its per-step wall_seconds (diagnostics.csv), i.e. the time loop
without set-up and output; SPlisHSPlasH, the time between its first and last step callbacks,
scaled to all steps (its boundary volume-map set-up, ≈ 10 s, is reported apart). Both
processes' total wall times are printed too. Thread counts: RAYON_NUM_THREADS for cmps,
OMP_NUM_THREADS for SPlisHSPlasH.
"""

import argparse
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
VENV = Path(os.environ.get("CMPS_COMPARE_VENV", Path.home() / ".cache" / "cmps-compare" / "venv"))

# The SPlisHSPlasH scene's geometry (DamBreakModel_2D.json): UnitBox scaled 4 × 4 and lifted
# by 2 m is the tank x ∈ [−2, 2], y ∈ [0, 4]; the fluid block spans x ∈ [−2, −0.5], y ∈ [0, 1.5].
# cmps puts the tank's inner corner at the origin.
TANK = 4.0
COLUMN = 1.5

FULL = {"radius": 0.005, "end": 1.0}
# --tiny: the scene's own radius (0.025 m, spacing 0.05 m, ≈ 900 fluid particles) for 0.05 s.
TINY = {"radius": 0.025, "end": 0.05}


def cmps_case(spacing, end, method):
    """The cmps dam break of the SPlisHSPlasH geometry (defaults elsewhere: water, MPS textbook
    parameters, Courant 0.2)."""
    margin = 6 * spacing
    return f"""schema_version = 1
[meta]
name = "compare_dam_break_{method}"
description = "SPlisHSPlasH DamBreakModel_2D geometry: {COLUMN} m column in a {TANK} m tank"
[domain]
dimension = 2
min = [{-margin}, {-margin}]
max = [{TANK + margin}, {TANK + margin}]
[particles]
spacing = {spacing}
[fluid]
gravity = [0.0, -9.81]
[[fluid.region]]
shape = "box"
min = [0.0, 0.0]
max = [{COLUMN}, {COLUMN}]
[[wall]]
tank = {{ min = [0.0, 0.0], max = [{TANK}, {TANK}] }}
[method]
pressure_gradient = "{method}"
[time]
end = {end}
[output]
interval = {end}
"""


def target_dir():
    out = subprocess.run(["cargo", "metadata", "--format-version", "1", "--no-deps"], cwd=ROOT, check=True, capture_output=True, text=True).stdout
    return Path(json.loads(out)["target_directory"])


def build_cmps():
    print("== building cmps (release) ==", flush=True)
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "cmps-cli"], cwd=ROOT, check=True)
    return target_dir() / "release" / "cmps"


def run_cmps(binary, spacing, end, method, threads, work):
    case = work / f"cmps_{method}.toml"
    case.write_text(cmps_case(spacing, end, method))
    out = work / f"out_{method}_t{threads}"
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    started = time.perf_counter()
    subprocess.run([str(binary), "run", str(case), "--out", str(out), "-q"], env=env, check=True)
    total = time.perf_counter() - started
    with open(out / "diagnostics.csv") as f:
        rows = list(csv.DictReader(f))[1:]  # the first row is the initial state
    loop = sum(float(r["wall_seconds"]) for r in rows)
    iterations = sum(int(r["cg_iterations"]) for r in rows) / max(len(rows), 1)
    return {
        "code": f"cmps {method.upper()}",
        "threads": threads,
        "fluid_particles": int(rows[-1]["fluid_particles"]) if rows else 0,
        "steps": len(rows),
        "loop_seconds": loop,
        "total_seconds": total,
        "note": f"CG {iterations:.1f} it/step",
    }


def gl_dispatch():
    """The system libGLdispatch.so.0, which pysplishsplash's import needs preloaded on Debian
    (without it the import crashes in the GL dispatch of the bundled GUI libraries)."""
    try:
        listing = subprocess.run(["ldconfig", "-p"], capture_output=True, text=True).stdout
    except OSError:
        return None
    for line in listing.splitlines():
        if "libGLdispatch.so.0" in line and "=>" in line:
            return line.split("=>")[1].strip()
    return None


def sph_python():
    """A Python that imports pysplishsplash, or (None, why)."""
    python = VENV / "bin" / "python"
    preload = gl_dispatch()
    env = dict(os.environ)
    if preload:
        env["LD_PRELOAD"] = preload
    if not python.exists():
        print(f"== installing pysplishsplash into {VENV} ==", flush=True)
        try:
            subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
            subprocess.run([str(python), "-m", "pip", "install", "--quiet", "pysplishsplash"], check=True)
        except (subprocess.CalledProcessError, OSError) as e:
            shutil.rmtree(VENV, ignore_errors=True)
            return None, env, f"pip install pysplishsplash failed ({e})"
    probe = subprocess.run([str(python), "-c", "import pysplishsplash"], env=env, capture_output=True, text=True)
    if probe.returncode != 0:
        hint = "" if preload else " (no libGLdispatch.so.0 found: `apt-get install libglvnd0` may fix it)"
        return None, env, f"import pysplishsplash failed with status {probe.returncode}{hint}: {probe.stderr.strip()[-300:]}"
    return python, env, None


def run_sph(python, env, radius, end, threads):
    # Passive waiting: OpenMP's default spinning collapses when the cores are shared (seen here:
    # 10× slower on two threads while other builds ran); cmps's rayon pool sleeps likewise.
    env = dict(env, OMP_NUM_THREADS=str(threads))
    env.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    started = time.perf_counter()
    out = subprocess.run([str(python), str(HERE / "splishsplash_run.py"), "--radius", str(radius), "--end", str(end)],
                         env=env, check=True, capture_output=True, text=True).stdout
    total = time.perf_counter() - started
    result = json.loads(out.strip().splitlines()[-1])
    return {
        "code": "SPlisHSPlasH DFSPH",
        "threads": threads,
        "fluid_particles": result["fluid_particles"],
        "steps": result["steps"],
        "loop_seconds": result["loop_seconds"],
        "total_seconds": total,
        "note": f"set-up {result['init_seconds']:.1f} s",
    }


def print_table(results):
    reference = {r["threads"]: r for r in results if r["code"].startswith("SPlisHSPlasH")}
    header = f"{'code':<20} {'thr':>3} {'fluid':>7} {'steps':>6} {'loop [s]':>9} {'total [s]':>9} {'particle-steps/s':>17} {'wall ratio':>10} {'throughput ratio':>16}  note"
    print(header)
    print("-" * len(header))
    for r in results:
        rate = r["fluid_particles"] * r["steps"] / r["loop_seconds"] if r["loop_seconds"] > 0 else float("nan")
        ref = reference.get(r["threads"])
        if ref and ref is not r and ref["loop_seconds"] > 0:
            ref_rate = ref["fluid_particles"] * ref["steps"] / ref["loop_seconds"]
            wall_ratio = f"{r['loop_seconds'] / ref['loop_seconds']:.2f}"
            rate_ratio = f"{rate / ref_rate:.3f}"
        else:
            wall_ratio = rate_ratio = "—"
        print(f"{r['code']:<20} {r['threads']:>3} {r['fluid_particles']:>7} {r['steps']:>6} {r['loop_seconds']:>9.2f} {r['total_seconds']:>9.2f} {rate:>17.3e} {wall_ratio:>10} {rate_ratio:>16}  {r['note']}")
    print("wall ratio = cmps loop time / SPlisHSPlasH loop time (same threads; > 1: cmps slower);")
    print("throughput ratio = cmps fluid-particle-steps/s / SPlisHSPlasH's (< 1: cmps slower per particle-step).")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tiny", action="store_true", help="coarse and short (CI): radius 0.025 m, 0.05 s")
    parser.add_argument("--threads", default="1,2", help="comma-separated thread counts (default 1,2)")
    parser.add_argument("--end", type=float, help="simulated time [s] (default 1, tiny 0.05)")
    parser.add_argument("--methods", default="mps,cmps", help="cmps pressure gradients to race (default mps,cmps)")
    parser.add_argument("--no-sph", action="store_true", help="run the cmps half only")
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args()
    setup = dict(TINY if args.tiny else FULL)
    if args.end is not None:
        setup["end"] = args.end
    threads = [int(t) for t in args.threads.split(",")]
    spacing = 2 * setup["radius"]

    python, env, why = (None, None, "--no-sph given") if args.no_sph else sph_python()
    if why:
        print(f"SPlisHSPlasH skipped: {why}. Running the cmps half only.", flush=True)
    binary = build_cmps()
    results = []
    with tempfile.TemporaryDirectory(prefix="cmps-compare-") as tmp:
        work = Path(tmp)
        for t in threads:
            if python:
                print(f"== SPlisHSPlasH DFSPH, radius {setup['radius']} m, {setup['end']} s, {t} thread(s) ==", flush=True)
                try:
                    results.append(run_sph(python, env, setup["radius"], setup["end"], t))
                except subprocess.CalledProcessError as e:
                    print(f"SPlisHSPlasH run failed (status {e.returncode}): {(e.stderr or '').strip()[-300:]}", flush=True)
            for method in args.methods.split(","):
                print(f"== cmps {method}, spacing {spacing} m, {setup['end']} s, {t} thread(s) ==", flush=True)
                results.append(run_cmps(binary, spacing, setup["end"], method, t, work))
    print()
    print_table(results)
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
