#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Reads a dataset file written by gridshield's HDF5 writer with h5py and compares it with
what the C++ side says it wrote.

usage: check_h5_dataset.py FILE.h5 EXPECT.json

EXPECT.json: {"datasets": {path: {"dtype": "F32"|"F64"|"I32"|"I64"|"U8"|"U64"|"BOOL",
"shape": [...], "values": [...] (flat, row-major)}}, "attributes": {name: string}}.
Every dataset of the file must be expected and vice versa (groups are walked), with the
same numpy dtype, shape and values (exact), and every root attribute must be a string with
the expected value. `infos/reference_action`, when present, must be float32 of the shape of
`actions` and finite. Exit 0 when all agree, 1 with a message otherwise.
"""
import json
import sys

import h5py
import numpy as np

NUMPY = {"F32": np.float32, "F64": np.float64, "I32": np.int32, "I64": np.int64,
         "U8": np.uint8, "U64": np.uint64, "BOOL": np.bool_}


def fail(msg):
    print("check_h5_dataset: " + msg)
    sys.exit(1)


def main(path, expect_path):
    with open(expect_path, "r", encoding="utf-8") as f:
        expect = json.load(f)
    want = expect["datasets"]
    with h5py.File(path, "r") as h5:
        found = {}
        h5.visititems(lambda name, obj: found.__setitem__(name, obj[()])
                      if isinstance(obj, h5py.Dataset) else None)
        if sorted(found) != sorted(want):
            fail(f"datasets {sorted(found)} != expected {sorted(want)}")
        for name, w in want.items():
            arr = np.asarray(found[name])
            dt = NUMPY[w["dtype"]]
            if arr.dtype != np.dtype(dt):
                fail(f"{name}: dtype {arr.dtype}, expected {np.dtype(dt)} ({w['dtype']})")
            if list(arr.shape) != list(w["shape"]):
                fail(f"{name}: shape {list(arr.shape)}, expected {w['shape']}")
            ref = np.array(w["values"], dtype=dt).reshape(w["shape"])
            if not np.array_equal(arr, ref):
                bad = np.flatnonzero(arr.ravel() != ref.ravel())
                i = int(bad[0])
                fail(f"{name}: {bad.size} values differ, first at flat index {i}: "
                     f"{arr.ravel()[i]!r} != {ref.ravel()[i]!r}")
        # the reference controller's setpoints, when recorded: one row per action
        if "infos/reference_action" in found:
            ref = np.asarray(found["infos/reference_action"])
            act = np.asarray(found["actions"])
            if ref.dtype != np.float32 or ref.shape != act.shape:
                fail(f"infos/reference_action: {ref.dtype} {ref.shape}, expected float32 "
                     f"{act.shape} (the shape of actions)")
            if not np.all(np.isfinite(ref)):
                fail("infos/reference_action has a non-finite value")
            print(f"check_h5_dataset: infos/reference_action {tuple(ref.shape)} float32 "
                  "beside actions")
        attrs = {k: v for k, v in h5.attrs.items()}
        for k, v in expect.get("attributes", {}).items():
            if k not in attrs:
                fail(f"attribute {k} missing")
            got = attrs[k]
            if isinstance(got, bytes):
                got = got.decode("utf-8")
            if not isinstance(got, str) or got != v:
                fail(f"attribute {k}: {got!r}, expected {v!r}")
    print(f"check_h5_dataset: {path}: {len(want)} datasets and "
          f"{len(expect.get('attributes', {}))} attributes agree")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__)
        sys.exit(2)
    main(sys.argv[1], sys.argv[2])
