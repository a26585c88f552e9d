#!/usr/bin/env python3
"""Dam break: the surge front against the experiments (Koshizuka et al. 1995; Martin & Moyce 1952).

Runs cases/dam_break_2d.toml (a water column L = 0.146 m wide and 2L high collapsing in a tank)
and plots the front Z = x/L against T = t*sqrt(2g/L). The front is the largest x of the fluid
particles within two spacings of the floor y = 0, plus half a spacing (the particle's centre
sits half a spacing inside the water's edge).

    python examples/dam_break.py                              # the case's spacing, to t = 0.3 s
    python examples/dam_break.py --spacing 0.008 --method cmps --out front.png

Needs the cmps package (pip install ./crates/cmps-py), numpy and matplotlib.
"""

import argparse
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # write files only; no display needed
import matplotlib.pyplot as plt
import numpy as np

import cmps

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data"
#: The front counts fluid particles within this many spacings of the floor (attached to it,
#: not splashed above).
FRONT_HEIGHT = 2.0


def read_data(path):
    """(T, Z) columns of a data file with '#' comment lines and a header line."""
    lines = [line for line in Path(path).read_text().splitlines() if line.strip() and not line.startswith("#")]
    return np.array([[float(v) for v in line.split(",")[:2]] for line in lines[1:]]).T


def front_history(case):
    """Simulated (T, Z) of the surge front of a dam-break case, one point per step."""
    l0 = case.get("particles.spacing")
    region = case.get("fluid.region.0")
    column = region["max"][0] - region["min"][0]  # L [m]
    g = -case.get("fluid.gravity")[1]
    time_scale = math.sqrt(2.0 * g / column)
    sim = cmps.Simulation(case)
    history = [(0.0, 1.0)]

    def record(report):
        x, y = sim.positions.T
        near_floor = (sim.kind == cmps.KIND_FLUID) & (y < FRONT_HEIGHT * l0)
        if near_floor.any():
            history.append((report.time * time_scale, (x[near_floor].max() + 0.5 * l0) / column))

    sim.run(callback=record, every=1)
    print(f"{case.name}: {sim.step_count} steps, {sim.particle_count} particles, t = {sim.time:.3f} s")
    return np.array(history).T


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", type=Path, default=ROOT / "cases" / "dam_break_2d.toml")
    parser.add_argument("--spacing", type=float, help="particle spacing l0 [m] (default: the case's)")
    parser.add_argument("--end", type=float, default=0.3, help="simulated time [s] (default 0.3)")
    parser.add_argument("--method", choices=["mps", "cmps"], help="pressure gradient (default: the case's)")
    parser.add_argument("--out", type=Path, default=Path("dam_break_front.png"), help="PNG to write")
    args = parser.parse_args(argv)

    overrides = {"time.end": args.end}
    if args.spacing is not None:
        overrides["particles.spacing"] = args.spacing
    if args.method is not None:
        overrides["method.pressure_gradient"] = args.method
    case = cmps.Case.from_toml(args.case).with_overrides(overrides)
    t, z = front_history(case)

    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.plot(t, z, "-", label=f"cmps ({case.get('method.pressure_gradient')}, "
                             f"l0 = {case.get('particles.spacing')} m)")
    for name, label, marker in [
        ("koshizuka_1995_dam_break_front.csv", "Koshizuka et al. 1995 (experiment)", "o"),
        ("martin_moyce_1952_surge_front.csv", "Martin & Moyce 1952 (experiment)", "s"),
    ]:
        data_t, data_z = read_data(DATA / name)
        ax.plot(data_t, data_z, marker, mfc="none", label=label)
    ax.set_xlabel(r"$T = t\sqrt{2g/L}$")
    ax.set_ylabel(r"$Z = x/L$")
    ax.set_title("Dam break: surge front")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
