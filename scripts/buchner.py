#!/usr/bin/env python3
"""Overlay the pressure probes of dam-break runs on a laboratory measurement, as p/(rho g H)
against t sqrt(g/H), and print the tables of docs/impact_pressure.md: first-impact time, first
peak and plateau of each run against the data's, with their errors, and the noise over the
plateau. Experiments (--experiment): Buchner's 2002 wall (cases/dam_break_buchner_2d.toml, the
default), SPHERIC Test 2's obstacle (Kleefsman et al. 2005, cases/spheric2_dam_break_3d.toml)
and Lobovsky et al.'s 2014 wall (cases/lobovsky_2014_dam_break_3d.toml).

The measures are those of tests/impact_pressure.rs and cmps_test_support::impact (same
definitions, same constants, in EXPERIMENTS):
- first impact: the first time p/(rho g H) exceeds the sensor's threshold;
- first peak: the largest mean of p over a window PEAK_WINDOW long that starts within the
  sensor's search interval after the first impact (a window, because a particle method's
  pressure spikes from step to step, and the data are digitised from plots of filtered signals);
- plateau: the mean of p over the sensor's plateau window (after the first peak, before the
  second impact); Buchner's P2 has none;
- noise: RMS over the noise window of p minus its moving mean over PEAK_WINDOW (a high-pass filter).
Time means are over time (trapezoids), as steps are not evenly spaced.

Usage: python scripts/buchner.py -o FIG.png [--experiment buchner|spheric2|lobovsky]
       [--probe NAME] [--sensor NAME] [--table] LABEL=DIR [...]
(--sensor: whose data and windows a probe is compared with; default the probe's name, or P1).
"""

import argparse
import csv
import math
import tomllib
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
# Each experiment: the column's height H [m], and each sensor's data file (with the sensor's name
# in its first column where the file holds several), impact threshold, peak search and windows.
# Buchner's P1: a quarter of the data's first peak; P2: a fifth of its peak (0.24), above the
# data's digitised noise before the water arrives (|p| < 0.03). Kleefsman's and Lobovsky's: a
# quarter of the digitised first peak (Kleefsman P1 2.02, P3 1.22; Lobovsky 2.84, 1.52, 0.83); the
# windows hold their plateaus before the second impact.
EXPERIMENTS = {
    "buchner": {"title": "Buchner 2002", "H": 0.6, "sensors": {
        "P1": {"file": "tests/data/buchner_2002_dam_break_wall_pressure_p1.csv", "threshold": 0.15,
               "search": 1.0, "plateau": (3.5, 4.8), "noise": (3.5, 4.8)},
        "P2": {"file": "tests/data/buchner_2002_dam_break_wall_pressure_p2.csv", "threshold": 0.05,
               "search": 1.0, "noise": (5.0, 6.0)}}},
    "spheric2": {"title": "Kleefsman et al. 2005", "H": 0.55, "sensors": {
        "P1": {"file": "tests/data/kleefsman_2005_spheric2_obstacle_pressure.csv", "column": "P1_z0.021m",
               "threshold": 0.5, "search": 0.5, "plateau": (4.5, 7.0), "noise": (4.5, 7.0)},
        "P3": {"file": "tests/data/kleefsman_2005_spheric2_obstacle_pressure.csv", "column": "P3_z0.101m",
               "threshold": 0.3, "search": 0.5, "plateau": (4.5, 7.0), "noise": (4.5, 7.0)}}},
    "lobovsky": {"title": "Lobovsky et al. 2014", "H": 0.3, "sensors": {
        "P1": {"file": "tests/data/lobovsky_2014_dam_break_wall_pressure.csv", "column": "P1_z3mm",
               "threshold": 0.7, "search": 0.5, "plateau": (4.0, 5.6), "noise": (4.0, 5.6)},
        "P3": {"file": "tests/data/lobovsky_2014_dam_break_wall_pressure.csv", "column": "P3_z30mm",
               "threshold": 0.38, "search": 0.5, "plateau": (4.0, 5.6), "noise": (4.0, 5.6)},
        "P4": {"file": "tests/data/lobovsky_2014_dam_break_wall_pressure.csv", "column": "P4_z80mm",
               "threshold": 0.2, "search": 0.5, "plateau": (4.0, 5.6), "noise": (4.0, 5.6)}}},
}
PEAK_WINDOW = 0.1


def read_data(spec):
    rows = [line for line in open(ROOT / spec["file"]) if not line.startswith("#")]
    records = list(csv.reader(rows[1:]))
    if "column" in spec:
        records = [r[1:] for r in records if r[0] == spec["column"]]
    t, p = zip(*[(float(a), float(b)) for a, b in records])
    order = np.argsort(t, kind="stable")
    return np.asarray(t)[order], np.asarray(p)[order]


def read_run(directory, probe, H):
    case = tomllib.loads((Path(directory) / "case.toml").read_text())
    rho = case["fluid"]["density"]
    g = math.hypot(*case["fluid"]["gravity"])
    with open(Path(directory) / "probes.csv") as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["time"]) for r in rows]) * math.sqrt(g / H)
    # A fluid-only probe reads NaN while no water is in reach: atmospheric (gauge) pressure.
    p = np.nan_to_num(np.array([float(r[probe]) for r in rows])) / (rho * g * H)
    return t, p


def window_mean(t, p, a, b):
    """Time mean of the piecewise-linear signal over [a, b]."""
    grid = np.concatenate(([a], t[(t > a) & (t < b)], [b]))
    values = np.interp(grid, t, p)
    return np.trapezoid(values, grid) / (b - a)


def measures(t, p, spec):
    threshold = spec["threshold"]
    above = np.nonzero(p > threshold)[0]
    if len(above) == 0:
        return None
    k = above[0]
    # Linear interpolation of the crossing between the samples on either side.
    t_impact = t[k] if k == 0 else t[k - 1] + (threshold - p[k - 1]) * (t[k] - t[k - 1]) / (p[k] - p[k - 1])
    # A run that ends before a window is not measured there (NaN).
    starts = [s for s in np.linspace(t_impact, t_impact + spec["search"], 201) if s + PEAK_WINDOW <= t[-1]]
    peak = max(window_mean(t, p, s, s + PEAK_WINDOW) for s in starts) if starts else float("nan")
    covered = "plateau" in spec and spec["plateau"][1] <= t[-1]
    plateau = window_mean(t, p, *spec["plateau"]) if covered else float("nan")
    a, b = spec["noise"]
    inside = (t >= a) & (t <= b)
    moving = np.array([window_mean(t, p, x - PEAK_WINDOW / 2, x + PEAK_WINDOW / 2) for x in t[inside]])
    noise = math.sqrt(np.mean((p[inside] - moving) ** 2)) if inside.any() else float("nan")
    return t_impact, peak, plateau, noise


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", help="LABEL=DIR, DIR holding probes.csv and case.toml")
    parser.add_argument("-o", "--output", required=True, help="PNG file to write")
    parser.add_argument("--probe", default="P1", help="the probe's column in probes.csv (default P1)")
    parser.add_argument("--experiment", choices=sorted(EXPERIMENTS), default="buchner", help="whose data (default buchner)")
    parser.add_argument("--sensor", help="the sensor compared with (default: the probe's name, or P1)")
    parser.add_argument("--table", action="store_true", help="print the markdown table of the measures")
    parser.add_argument("--ylim", type=float, default=1.2, help="upper limit of p/(rho g H) drawn (default 1.2)")
    args = parser.parse_args()
    experiment = EXPERIMENTS[args.experiment]
    H = experiment["H"]
    sensor = args.sensor or (args.probe if args.probe in experiment["sensors"] else "P1")
    if sensor not in experiment["sensors"]:
        parser.error(f"--sensor: {args.experiment} has sensors {', '.join(experiment['sensors'])}, not {sensor}")
    spec = experiment["sensors"][sensor]
    t_data, p_data = read_data(spec)
    reference = measures(t_data, p_data, spec)

    fig, ax = plt.subplots(figsize=(10, 4.5))
    rows, runs_read = [], []
    for run in args.runs:
        label, _, directory = run.partition("=")
        t, p = read_run(directory, args.probe, H)
        runs_read.append((t, p))
        # Each step's reading faint, its moving mean over PEAK_WINDOW bold.
        line, = ax.plot(t, p, lw=0.3, alpha=0.3)
        grid = np.arange(t[0] + PEAK_WINDOW / 2, t[-1] - PEAK_WINDOW / 2, PEAK_WINDOW / 5)
        smooth = [window_mean(t, p, x - PEAK_WINDOW / 2, x + PEAK_WINDOW / 2) for x in grid]
        ax.plot(grid, smooth, lw=1.6, color=line.get_color(), label=f"{label} (mean over {PEAK_WINDOW} in t√(g/H))")
        rows.append((label, measures(t, p, spec)))
    ax.plot(t_data, p_data, "k.-", lw=1.2, ms=3, label=f"{experiment['title']}, {sensor} (experiment)")
    ax.axhline(spec["threshold"], color="0.6", lw=0.5, ls=":")
    if "plateau" in spec:
        ax.axvspan(*spec["plateau"], color="0.9", zorder=0, label="plateau window")
    runs_end = max(r[0][-1] for r in runs_read) if runs_read else t_data.max()
    ax.set_xlim(max(0.0, reference[0] - 0.8), min(t_data.max(), max(runs_end, 7.0)) + 0.2)
    ax.set_ylim(-0.2, args.ylim)
    ax.set_xlabel(r"$t\sqrt{g/H}$")
    ax.set_ylabel(r"$p/(\rho g H)$")
    ax.set_title(f"Dam break, pressure at probe {args.probe} (H = {H} m)")
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(args.output, dpi=130)
    print(f"wrote {args.output}")

    if args.table:
        t0, peak0, plateau0, _ = reference
        print("| run | first impact t√(g/H) | error | peak p/(ρgH) | error | plateau p/(ρgH) | error | noise (RMS) |")
        print("|---|---|---|---|---|---|---|---|")
        print(f"| experiment | {t0:.3f} | — | {peak0:.3f} | — | {plateau0:.3f} | — | — |".replace("nan", "—"))
        for label, m in rows:
            if m is None:
                print(f"| {label} | no impact | | | | | | |")
                continue
            ti, peak, plateau, noise = m
            err = lambda x, x0: "—" if math.isnan(x) or math.isnan(x0) else f"{100 * (x - x0) / x0:+.1f} %"  # noqa: E731
            print(f"| {label} | {ti:.3f} | {err(ti, t0)} | {peak:.3f} | {err(peak, peak0)} | {plateau:.3f} | {err(plateau, plateau0)} | {noise:.3f} |".replace("nan", "—"))


if __name__ == "__main__":
    main()
