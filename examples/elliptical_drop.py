#!/usr/bin/env python3
"""Elliptical drop: linear and angular momentum of MPS against CMPS (Khayyer & Gotoh 2008, Fig. 2).

Runs the drop (a circle with u = -100x, v = +100y and no gravity, whose total momentum is zero
and must stay so) once per case and plots |G(t)| (linear momentum) and |H(t) - H(0)| (angular
momentum about the origin) on log axes. CMPS keeps both at round-off; MPS does not. Values that
are exactly zero cannot be drawn on a log axis and are left out.

    python examples/elliptical_drop.py                        # both cases at their own spacing
    python examples/elliptical_drop.py --spacing 0.05 --end 0.004 --out drop.png
    python examples/elliptical_drop.py --cases my_mps.toml my_cmps.toml

Needs the cmps package (pip install ./crates/cmps-py), numpy and matplotlib.
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # write files only; no display needed
import matplotlib.pyplot as plt
import numpy as np

import cmps

ROOT = Path(__file__).resolve().parent.parent
CASES = [ROOT / "cases" / "elliptical_drop_mps.toml", ROOT / "cases" / "elliptical_drop_cmps.toml"]


def momentum_history(case):
    """Time, |G| and |H - H(0)| of every step of a run (the initial state included)."""
    sim = cmps.Simulation(case)
    rows = [sim.diagnostics()]
    while not sim.finished:
        sim.step()
        rows.append(sim.diagnostics())
    d = sim.dimension
    axes = "xyz"[:d]
    angular = ["angular_momentum"] if d == 2 else [f"angular_momentum_{a}" for a in "xyz"]
    t = np.array([r["time"] for r in rows])
    g = np.array([[r[f"momentum_{a}"] for a in axes] for r in rows])
    h = np.array([[r[k] for k in angular] for r in rows])
    print(f"{case.name}: {sim.step_count} steps, {sim.particle_count} particles, "
          f"max |G| = {np.abs(g).max():.3e}, max |H - H0| = {np.abs(h - h[0]).max():.3e}")
    return t, np.linalg.norm(g, axis=1), np.linalg.norm(h - h[0], axis=1)


def positive(values):
    """The values with zeros (and negatives) masked, for a log axis."""
    return np.where(values > 0, values, np.nan)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=Path, nargs="+", default=CASES, help="case files (default: MPS and CMPS)")
    parser.add_argument("--spacing", type=float, help="particle spacing l0 [m] (default: each case's)")
    parser.add_argument("--end", type=float, help="simulated time [s] (default: each case's)")
    parser.add_argument("--out", type=Path, default=Path("elliptical_drop_momentum.png"), help="PNG to write")
    args = parser.parse_args(argv)

    overrides = {}
    if args.spacing is not None:
        overrides["particles.spacing"] = args.spacing
    if args.end is not None:
        overrides["time.end"] = args.end

    fig, (ax_g, ax_h) = plt.subplots(1, 2, figsize=(10, 4))
    for path in args.cases:
        case = cmps.Case.from_toml(path).with_overrides(overrides)
        t, g, h = momentum_history(case)
        label = f"{case.get('method.pressure_gradient').upper()} ({case.name})"
        ax_g.semilogy(t, positive(g), label=label)
        ax_h.semilogy(t, positive(h), label=label)
    ax_g.set_title("linear momentum")
    ax_g.set_ylabel(r"$|G(t)|$ [kg m/s]")
    ax_h.set_title("angular momentum")
    ax_h.set_ylabel(r"$|H(t) - H(0)|$ [kg m$^2$/s]")
    for ax in (ax_g, ax_h):
        ax.set_xlabel("t [s]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.suptitle("Elliptical drop: momentum conservation")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
