#!/usr/bin/env python3
"""Compares two evaluations of the same points (scripts/edge_check.sh, docs/edge.md).

    edge_parity.py LABEL GOT.csv WANT.csv f64|f32 TOLERANCE [--same-bits]

Both files are CSV with a header and rows `vessel,x_m,t_s,u,P,A,Q` (hemopinn-eval --grid, or
the C kernel's harness). The points must be the same, row by row. For each field it prints the
largest |got - want| over the largest |want| (relative of the maximum, as the parity tests
measure), how many values are the same bits in the given precision, and the largest distance
in units in the last place (ulp) of that precision. Exits 1 if a field's relative error is over
TOLERANCE, or, with --same-bits, if any value differs in a bit. Standard library only: CI runs
it with the system's python3.
"""

import struct
import sys

FIELDS = ("u", "P", "A", "Q")


def read(path):
    with open(path, encoding="ascii") as f:
        lines = f.read().splitlines()
    rows = []
    for n, line in enumerate(lines[1:], start=2):
        cells = line.split(",")
        if len(cells) != 7:
            sys.exit(f"{path}:{n}: expected vessel,x_m,t_s,u,P,A,Q, got '{line}'")
        rows.append((int(cells[0]), float(cells[1]), float(cells[2]), [float(c) for c in cells[3:]]))
    return rows


def ordinal(value, precision):
    """The value's position on the line of floats of the precision (adjacent floats differ by 1)."""
    if precision == "f32":
        (bits,) = struct.unpack("<i", struct.pack("<f", value))
    else:
        (bits,) = struct.unpack("<q", struct.pack("<d", value))
    return bits if bits >= 0 else -(bits & (2 ** (31 if precision == "f32" else 63) - 1))


def rounded(value, precision):
    return struct.unpack("<f", struct.pack("<f", value))[0] if precision == "f32" else value


def main(argv):
    if len(argv) not in (6, 7) or argv[4] not in ("f64", "f32") or (len(argv) == 7 and argv[6] != "--same-bits"):
        sys.exit(__doc__)
    label, got_path, want_path, precision, tolerance = argv[1], argv[2], argv[3], argv[4], float(argv[5])
    same_bits = len(argv) == 7
    got, want = read(got_path), read(want_path)
    if len(got) != len(want):
        sys.exit(f"{label}: {len(got)} points against {len(want)}")
    for n, (g, w) in enumerate(zip(got, want), start=2):
        if g[:3] != w[:3]:
            sys.exit(f"{label}: row {n} is the point {g[:3]} against {w[:3]}")
    failed = False
    parts = []
    for k, name in enumerate(FIELDS):
        gs = [rounded(g[3][k], precision) for g in got]
        ws = [rounded(w[3][k], precision) for w in want]
        scale = max(abs(w) for w in ws)
        error = max(abs(g - w) for g, w in zip(gs, ws)) / scale
        same = sum(g == w for g, w in zip(gs, ws))
        ulps = max(abs(ordinal(g, precision) - ordinal(w, precision)) for g, w in zip(gs, ws))
        parts.append(f"{name} {error:.2e} ({same}/{len(gs)} same bits, max {ulps} ulp)")
        failed |= error > tolerance or (same_bits and same != len(gs))
    verdict = "FAIL" if failed else "ok"
    rule = "every bit" if same_bits else f"<= {tolerance:g} relative"
    print(f"edge parity {label} [{precision}, {rule}]: {'; '.join(parts)}: {verdict}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
