#!/usr/bin/env python3
"""same_summaries.py BEFORE AFTER: compares every summary.json under BEFORE with the one of the
same folder under AFTER (folders made by scripts/summaries.sh), value by value and bit for bit,
leaving out wall times and run ids. Prints one line per run; exits 1 if any value differs or a
run is missing."""
import json
import os
import sys

SKIPPED = ("wall", "run_id")


def values(x, path=""):
    """Every leaf of a JSON value with its path."""
    if isinstance(x, dict):
        for k, v in x.items():
            yield from values(v, f"{path}.{k}")
    elif isinstance(x, list):
        for i, v in enumerate(x):
            yield from values(v, f"{path}[{i}]")
    else:
        yield path, x


def main(before, after):
    bad = 0
    for run in sorted(os.listdir(before)):
        a_path = os.path.join(before, run, "summary.json")
        b_path = os.path.join(after, run, "summary.json")
        if not os.path.isfile(a_path):
            continue
        if not os.path.isfile(b_path):
            print(f"{run}: missing in {after}")
            bad += 1
            continue
        with open(a_path) as f:
            a = dict(values(json.load(f)))
        with open(b_path) as f:
            b = dict(values(json.load(f)))
        keys = [k for k in sorted(set(a) | set(b)) if not any(s in k for s in SKIPPED)]
        diffs = [(k, a.get(k), b.get(k)) for k in keys if a.get(k) != b.get(k)]
        shown = "; ".join(f"{k}: {x} -> {y}" for k, x, y in diffs[:5])
        print(f"{run}: {len(keys)} values, {len(diffs)} differ" + (f" ({shown})" if diffs else ""))
        bad += bool(diffs)
    return 1 if bad else 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1], sys.argv[2]))
