#!/usr/bin/env python3
"""Side-by-side race on one machine, in one invocation: SPlisHSPlasH (DFSPH, its 2D dam break
DamBreakModel_2D.json) against cmps (MPS and CMPS) from the same initial state — a 1.5 m ×
1.5 m water column 2.5 cm above the floor and 2.5 cm from the left wall of a 4 m × 4 m tank,
cmps running cases/dam_break_splishsplash_2d.toml — at particle radius 0.005 m (cmps spacing
0.01 m), 1 s simulated, on one thread and on two. Prints wall time of the time loop, steps,
particle-steps per second, and the ratios cmps / SPlisHSPlasH.

    python benches/compare/compare.py            # the full race (≈ 1 h on two cores)
    python benches/compare/compare.py --tiny     # coarse and short: what CI runs

cmps is $CMPS_BIN when that is set, else built in release (`cargo build -p cmps-cli`).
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

try:
    import tomllib  # Python 3.11+
except ImportError:
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
VENV = Path(os.environ.get("CMPS_COMPARE_VENV", Path.home() / ".cache" / "cmps-compare" / "venv"))

# The race's geometry lives in one place, the cmps case below; cmps runs it with overrides of
# spacing, end time, method and output interval. SPlisHSPlasH's scene (data/Scenes/
# DamBreakModel_2D.json of pysplishsplash 2.19) says: the tank is models/UnitBox.obj (the cube
# [-0.5, 0.5]^3) scaled [4, 4, 1] and translated [0, 2, 0], i.e. x in [-2, 2], y in [0, 4]
# (boundary by volume map on its inner face: mapInvert, mapThickness 0); one FluidBlock from
# start [-2, 0] to end [-0.5, 1.5], translated [0.025, 0.025], i.e. x in [-1.975, -0.475],
# y in [0.025, 1.525]; particleRadius 0.025 (spacing 0.05; the race sets it). The cmps case is
# the same scene shifted by +2 m in x: tank [0, 4]^2 (open at the top, which the water does not
# reach in 1 s), region box [0.025, 0.025]-[1.525, 1.525].
# check_geometry() compares the two whenever SPlisHSPlasH is installed. One difference remains,
# in how the box is sampled: SPlisHSPlasH puts its first and last particle centres one diameter
# inside the block (149 x 149 particles at radius 0.005, water 1.49 m wide, its base 3.0 cm up),
# cmps fills the box exactly, centres half a spacing inside (150 x 150, 1.50 m, base 2.5 cm up).
CASE = ROOT / "cases" / "dam_break_splishsplash_2d.toml"
SCENE = "DamBreakModel_2D.json"

FULL = {"radius": 0.005, "end": 1.0}
# --tiny: the scene's own radius (0.025 m, spacing 0.05 m, ≈ 900 fluid particles) for 0.05 s.
TINY = {"radius": 0.025, "end": 0.05}


def read_case():
    with open(CASE, "rb") as f:
        return tomllib.load(f)


def cmps_overrides(spacing, end, method):
    """`cmps run` overrides: spacing, end time, method and one frame at the end."""
    sets = {
        "particles.spacing": spacing,
        "time.end": end,
        "method.pressure_gradient": f'"{method}"',
        "output.interval": end,
    }
    return [arg for key, value in sets.items() for arg in ("--set", f"{key}={value}")]


def check_geometry(case, python):
    """Compares SPlisHSPlasH's scene with the cmps case (tank and fluid block, shifted so the
    tanks' inner lower-left corners meet); prints what it finds, returns True if they agree."""
    data = python.parent / "data"
    with open(data / "Scenes" / SCENE) as f:
        scene = json.load(f)
    (box,) = [b for b in scene["RigidBodies"] if b.get("isWall")]
    with open(data / "models" / Path(box["geometryFile"]).name) as f:
        vertices = [[float(v) for v in line.split()[1:3]] for line in f if line.startswith("v ")]
    tank = [[min(v[k] for v in vertices) * box["scale"][k] + box["translation"][k] for k in range(2)],
            [max(v[k] for v in vertices) * box["scale"][k] + box["translation"][k] for k in range(2)]]
    (block,) = scene["FluidBlocks"]
    fluid = [[block[end][k] * block["scale"][k] + block["translation"][k] for k in range(2)] for end in ("start", "end")]
    shift = tank[0]
    sph = {key: [[round(x - s, 9) for x, s in zip(c, shift)] for c in corners] for key, corners in (("tank", tank), ("block", fluid))}
    (cmps_tank,) = [w["tank"] for w in case["wall"] if "tank" in w]
    (region,) = case["fluid"]["region"]
    ours = {"tank": [cmps_tank["min"], cmps_tank["max"]], "block": [region["min"], region["max"]]}
    agree = all(abs(a - b) < 1e-9 for key in sph for c, d in zip(sph[key], ours[key]) for a, b in zip(c, d))
    print(f"== geometry: SPlisHSPlasH {SCENE} (shifted by {[round(-s, 9) + 0.0 for s in shift]}) tank {sph['tank']}, block {sph['block']}; "
          f"{CASE.name} tank {ours['tank']}, block {ours['block']}: {'same' if agree else 'DIFFERENT'} ==", flush=True)
    return agree


def target_dir():
    out = subprocess.run(["cargo", "metadata", "--format-version", "1", "--no-deps"], cwd=ROOT, check=True, capture_output=True, text=True).stdout
    return Path(json.loads(out)["target_directory"])


def build_cmps():
    """The cmps binary: $CMPS_BIN when set (scripts/test.sh sets it to the binary it has just
    built and tested, so the race does not build cmps-cli again with other features), else a
    release build of cmps-cli."""
    if os.environ.get("CMPS_BIN"):
        binary = Path(os.environ["CMPS_BIN"])
        if not binary.is_file():
            sys.exit(f"CMPS_BIN={binary} does not exist")
        print(f"== cmps: {binary} (CMPS_BIN) ==", flush=True)
        return binary
    print("== building cmps (release) ==", flush=True)
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "cmps-cli"], cwd=ROOT, check=True)
    return target_dir() / "release" / "cmps"


def run_cmps(binary, spacing, end, method, threads, work):
    out = work / f"out_{method}_t{threads}"
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    started = time.perf_counter()
    command = [str(binary), "run", str(CASE), "--out", str(out), "-q", *cmps_overrides(spacing, end, method)]
    subprocess.run(command, env=env, check=True)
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

    case = read_case()
    python, env, why = (None, None, "--no-sph given") if args.no_sph else sph_python()
    if why:
        print(f"SPlisHSPlasH skipped: {why}. Running the cmps half only.", flush=True)
    else:
        check_geometry(case, python)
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
