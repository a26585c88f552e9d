#!/usr/bin/env python3
"""Plot the drift of total linear momentum |G_x(t) - G_x(0)| and of angular momentum |H(t) - H(0)| of several runs,
like Fig. 2 of Khayyer & Gotoh (2008), from their diagnostics.csv files.

Usage: python scripts/plot_momentum.py -o FIG.png LABEL=DIR [LABEL=DIR ...]
"""

import argparse
import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    t = [float(r["time"]) for r in rows]
    g0 = float(rows[0]["momentum_x"])
    g = [abs(float(r["momentum_x"]) - g0) for r in rows]
    h0 = float(rows[0]["angular_momentum"])
    dh = [abs(float(r["angular_momentum"]) - h0) for r in rows]
    return t, g, dh


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", help="LABEL=DIR, DIR holding diagnostics.csv")
    parser.add_argument("-o", "--output", required=True, help="PNG file to write")
    args = parser.parse_args()
    fig, (ax_g, ax_h) = plt.subplots(1, 2, figsize=(11, 4.2))
    for run in args.runs:
        label, _, directory = run.partition("=")
        t, g, dh = read(Path(directory) / "diagnostics.csv")
        floor = 1e-18  # log axes: exact zeros are drawn at the floor; t = 0 (zero drift) is left out
        ax_g.semilogy([1e3 * x for x in t[1:]], [max(x, floor) for x in g[1:]], label=label)
        ax_h.semilogy([1e3 * x for x in t[1:]], [max(x, floor) for x in dh[1:]], label=label)
        print(f"{label}: max |G_x - G_x(0)| = {max(g):.3e} kg m/s, max |H - H0| = {max(dh):.3e} kg m^2/s")
    ax_g.set(xlabel="t [ms]", ylabel="|G_x(t) - G_x(0)| [kg m/s]", title="(a) total x linear momentum drift")
    ax_h.set(xlabel="t [ms]", ylabel="|H(t) - H(0)| [kg m²/s]", title="(b) total angular momentum drift")
    for ax in (ax_g, ax_h):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.suptitle("Elliptical drop (Khayyer & Gotoh 2008, Fig. 2)")
    fig.tight_layout()
    fig.savefig(args.output, dpi=120)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
