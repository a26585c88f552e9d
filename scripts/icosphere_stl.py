#!/usr/bin/env python3
"""Write an icosphere as a binary STL: the icosahedron's 20 faces split LEVELS times into four,
the new vertices pushed out onto the sphere, every triangle counter-clockwise seen from outside
(normals out, as `[[wall]] stl` wants them). Its vertices lie on the sphere and its faces just
inside it.

Usage: python scripts/icosphere_stl.py OUT.stl RADIUS CX CY CZ LEVELS

cases/geometry/sphere_r0.075.stl is `python scripts/icosphere_stl.py
cases/geometry/sphere_r0.075.stl 0.075 0.15 0.15 0.15 2` (320 triangles).
"""

import math
import struct
import sys


def icosphere(levels):
    g = (1 + math.sqrt(5)) / 2
    corners = [(-1, g, 0), (1, g, 0), (-1, -g, 0), (1, -g, 0), (0, -1, g), (0, 1, g),
               (0, -1, -g), (0, 1, -g), (g, 0, -1), (g, 0, 1), (-g, 0, -1), (-g, 0, 1)]
    unit = [normalise(c) for c in corners]
    faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
             (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
             (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    for _ in range(levels):
        midpoint = {}

        def split(a, b):
            key = (min(a, b), max(a, b))
            if key not in midpoint:
                unit.append(normalise([(p + q) / 2 for p, q in zip(unit[a], unit[b])]))
                midpoint[key] = len(unit) - 1
            return midpoint[key]

        new = []
        for a, b, c in faces:
            ab, bc, ca = split(a, b), split(b, c), split(c, a)
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new
    return unit, faces


def normalise(v):
    n = math.sqrt(sum(x * x for x in v))
    return [x / n for x in v]


def main():
    if len(sys.argv) != 7:
        sys.exit(__doc__)
    out, radius, cx, cy, cz, levels = sys.argv[1], *map(float, sys.argv[2:6]), int(sys.argv[6])
    unit, faces = icosphere(levels)
    points = [[cx + radius * u[0], cy + radius * u[1], cz + radius * u[2]] for u in unit]
    with open(out, "wb") as f:
        f.write(b"icosphere written by scripts/icosphere_stl.py".ljust(80, b" "))
        f.write(struct.pack("<I", len(faces)))
        for face in faces:
            a, b, c = (points[i] for i in face)
            u = [b[k] - a[k] for k in range(3)]
            w = [c[k] - a[k] for k in range(3)]
            n = normalise([u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]])
            f.write(struct.pack("<12fH", *n, *a, *b, *c, 0))
    print(f"{out}: {len(faces)} triangles")


if __name__ == "__main__":
    main()
