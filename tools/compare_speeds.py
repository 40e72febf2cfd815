#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# Compares the rotor speeds of two gridshield_simulate runs of the same case (trajectory.csv,
# same times): per unit, max over time of |w_A - w_B| against run B's own excursion
# max |w_B - 1| (docs/plant.md#network-and-loads uses it for constant-power against
# constant-impedance loads).
# Usage: python3 tools/compare_speeds.py A/trajectory.csv B/trajectory.csv
import csv
import sys


def read(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    head, data = rows[0], [[float(v) for v in r] for r in rows[1:] if r]
    return head, data


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: compare_speeds.py A/trajectory.csv B/trajectory.csv")
    ha, a = read(sys.argv[1])
    hb, b = read(sys.argv[2])
    if ha != hb or len(a) != len(b):
        sys.exit("the two files differ in columns or rows")
    cols = [k for k, name in enumerate(ha) if name.startswith("omega_")]
    print("unit           max|wA-wB| (p.u.)  max|wB-1| (p.u.)  ratio")
    for k in cols:
        diff = max(abs(ra[k] - rb[k]) for ra, rb in zip(a, b))
        exc = max(abs(rb[k] - 1.0) for rb in b)
        print(f"{ha[k][6:]:<14} {diff:17.3e}  {exc:16.3e}  {diff / exc if exc > 0 else float('nan'):5.2f}")


if __name__ == "__main__":
    main()
