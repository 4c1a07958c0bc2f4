#!/usr/bin/python3
"""Two runs' summary.json must be identical except for the fields named on the command line.

usage: compare_summaries.py A/summary.json B/summary.json FIELD...

A FIELD is a key name (matched exactly, at any depth) that may differ: wall-clock times and the fields
that only say where a run's bed came from or how it was spread.  Every named field must occur in A,
so that a renamed field cannot slip through unnoticed.  Exit 1 with the first difference otherwise.
"""
import json
import sys

a_path, b_path, *fields = sys.argv[1:]
allowed = set(fields)
a, b = (json.load(open(p)) for p in (a_path, b_path))
seen = set()


def diff(x, y, path):
    if isinstance(x, dict) and isinstance(y, dict):
        for k in sorted(set(x) | set(y)):
            if k in allowed:
                seen.add(k)
                continue
            if k not in x or k not in y:
                return f"{path}.{k}: only in {'B' if k not in x else 'A'}"
            d = diff(x[k], y[k], f"{path}.{k}")
            if d:
                return d
        return None
    if isinstance(x, list) and isinstance(y, list):
        if len(x) != len(y):
            return f"{path}: {len(x)} vs {len(y)} entries"
        for i, (u, v) in enumerate(zip(x, y)):
            d = diff(u, v, f"{path}[{i}]")
            if d:
                return d
        return None
    return None if x == y else f"{path}: {x!r} vs {y!r}"


d = diff(a, b, "")
if d:
    sys.exit(f"summaries differ at {d}")
missing = allowed - seen
if missing:
    sys.exit(f"named fields not in the summary (renamed?): {sorted(missing)}")
print(f"summary.json identical apart from {sorted(allowed)}")
