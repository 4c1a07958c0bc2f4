#!/usr/bin/python3
"""Checksums of what short shipped runs computed, for the behaviour-unchanged guard (tests/checksums).

usage: checksums.py RUN_DIR...      prints one line per dataset / diagnosis field: "<run>:<name> <sha256>"

results.h5: every dataset, its dtype, shape and raw bytes (bit for bit).  diagnosis.json: every number
and string but the wall-clock times (named here: wall_s, sim_wall_s) and the data file's path, the JSON text of each top-level
entry with keys sorted and floats written exactly (repr).  Attributes that only name files or times
are not hashed.
"""
import hashlib
import json
import os
import sys

import h5py
import numpy as np

WALL = {"wall_s", "sim_wall_s"}
NAMES_A_FILE = {"data"}  # diagnosis.json's path of the measured data (the work folder differs between runs)


def h5_lines(tag, path):
    out = []

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            a = obj[()]
            arr = np.asarray(a)
            h = hashlib.sha256()
            h.update(str(arr.dtype).encode())
            h.update(str(arr.shape).encode())
            h.update(arr.tobytes() if arr.dtype.kind != "O" else repr(arr.tolist()).encode())
            out.append(f"{tag}:{name} {h.hexdigest()}")

    with h5py.File(path, "r") as f:
        f.visititems(visit)
    return out


def strip(x):
    if isinstance(x, dict):
        return {k: strip(v) for k, v in x.items() if k not in WALL}
    if isinstance(x, list):
        return [strip(v) for v in x]
    if isinstance(x, float):
        return repr(x)
    return x


def json_lines(tag, path):
    j = {k: v for k, v in strip(json.load(open(path))).items() if k not in NAMES_A_FILE}
    return [f"{tag}:{k} {hashlib.sha256(json.dumps(v, sort_keys=True).encode()).hexdigest()}" for k, v in sorted(j.items())]


lines = []
for d in sys.argv[1:]:
    tag = os.path.basename(os.path.normpath(d))
    if os.path.exists(os.path.join(d, "results.h5")):
        lines += h5_lines(tag, os.path.join(d, "results.h5"))
    if os.path.exists(os.path.join(d, "diagnosis.json")):
        lines += json_lines(tag, os.path.join(d, "diagnosis.json"))
print("\n".join(sorted(lines)))
