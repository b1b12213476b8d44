#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""How well can *any* predictor do on the box set with this simulator?

Reads the candidates simulated by `afford simulate --set box` and the meshes
written by `afford objects --set box`, and groups the Top-template grasps by
geometry that a perfect perception system would know:

  ext   the object's extent along the closing axis x (must fit the 14 cm opening)
  off   the grasp origin's offset from the object's middle along x
  align max |x . e_i| over the object's axes (1 = closing across two parallel faces)

A grasp is "ideal" when ext <= 9 cm, |off| < 1.5 cm and align >= 0.9: centred,
square to two parallel faces that fit the hand. The success rate of the ideal
grasps is a ceiling for a predictor that reasons about geometry alone; the
rest of the outcomes are what the hold test decides (docs/results.md).

usage:
  build/bin/afford objects --set box --out /tmp/box
  build/bin/afford simulate --set box --out /tmp/box/grasps.csv
  python3 docs/grasp_ceiling.py /tmp/box /tmp/box/grasps.csv
"""
import csv
import math
import os
import sys
from collections import defaultdict


def read_obj_vertices(path):
    v = []
    with open(path) as f:
        for line in f:
            if line.startswith("v "):
                _, x, y, z = line.split()[:4]
                v.append((float(x), float(y), float(z)))
    return v


def x_axis(qw, qx, qy, qz):
    """First column of the rotation matrix of a unit quaternion."""
    return (1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy + qw * qz), 2 * (qx * qz - qw * qy))


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    objects_dir, grasps_csv = sys.argv[1], sys.argv[2]
    vertices = {}
    rows = defaultdict(lambda: [0, 0])  # key -> [n, successes]
    outcomes = defaultdict(int)
    with open(grasps_csv) as f:
        for row in csv.DictReader(f):
            if row["template"] != "Top":
                continue
            name = row["object"]
            if name not in vertices:
                vertices[name] = read_obj_vertices(os.path.join(objects_dir, name + ".obj"))
            x = x_axis(*(float(row[k]) for k in ("qw", "qx", "qy", "qz")))
            proj = [x[0] * p[0] + x[1] * p[1] + x[2] * p[2] for p in vertices[name]]
            lo, hi = min(proj), max(proj)
            origin = (float(row["x"]), float(row["y"]), float(row["z"]))
            off = sum(a * b for a, b in zip(x, origin)) - 0.5 * (lo + hi)
            align = max(abs(c) for c in x)
            ok = row["outcome"] == "success"
            ideal = hi - lo <= 0.09 and abs(off) < 0.015 and align >= 0.9
            for key in ("all top", "ideal" if ideal else "not ideal"):
                rows[key][0] += 1
                rows[key][1] += ok
            if ideal:
                rows["ideal " + name][0] += 1
                rows["ideal " + name][1] += ok
                outcomes[row["outcome"]] += 1
    print("group,grasps,success_rate")
    for key in sorted(rows):
        n, s = rows[key]
        print(f"{key},{n},{s / n:.3f}")
    total = sum(outcomes.values()) or 1
    print("\noutcome of the ideal grasps,share")
    for k, n in sorted(outcomes.items(), key=lambda kv: -kv[1]):
        print(f"{k},{n / total:.3f}")


if __name__ == "__main__":
    main()
