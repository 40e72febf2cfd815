#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Independent safetensors reader (numpy + json only) for the C++ writer's files.

usage: check_safetensors.py FILE EXPECT.json

Checks the format rules: an 8-byte little-endian header length N, a JSON header of N bytes
(UTF-8, may be padded with spaces) mapping tensor names to {dtype, shape, data_offsets} plus an
optional "__metadata__" of string values, offsets relative to the data section that start at 0,
are contiguous and non-overlapping, cover exactly the rest of the file, and agree with
dtype size x prod(shape); data little-endian, row-major. Then compares every tensor's dtype,
shape and values, and the metadata, with EXPECT.json ({"tensors": {name: {"dtype", "shape",
"values" (flat)}}, "metadata": {key: value}}). Exit 0 when all agree, 1 with a message otherwise.
"""
import json
import sys

import numpy as np

DTYPES = {
    "F64": "<f8", "F32": "<f4", "F16": "<f2", "I64": "<i8", "I32": "<i4", "I16": "<i2",
    "I8": "i1", "U64": "<u8", "U32": "<u4", "U16": "<u2", "U8": "u1", "BOOL": "?",
}


def fail(msg):
    print("check_safetensors: " + msg)
    sys.exit(1)


def main(path, expect_path):
    with open(path, "rb") as f:
        blob = f.read()
    with open(expect_path, "r", encoding="utf-8") as f:
        expect = json.load(f)
    if len(blob) < 8:
        fail(f"{path}: {len(blob)} bytes, shorter than the 8-byte header length")
    n = int.from_bytes(blob[:8], "little")
    if 8 + n > len(blob):
        fail(f"{path}: header length {n} runs past the end ({len(blob)} bytes)")
    header = json.loads(blob[8:8 + n].decode("utf-8"))
    if not isinstance(header, dict):
        fail("header is not a JSON object")
    data = blob[8 + n:]
    meta = header.pop("__metadata__", {})
    if not all(isinstance(k, str) and isinstance(v, str) for k, v in meta.items()):
        fail("__metadata__ values must all be strings")
    spans = []
    for name, t in header.items():
        if set(t) != {"dtype", "shape", "data_offsets"}:
            fail(f"tensor {name}: keys {sorted(t)}")
        if t["dtype"] not in DTYPES:
            fail(f"tensor {name}: unknown dtype {t['dtype']}")
        b, e = t["data_offsets"]
        count = int(np.prod(t["shape"], dtype=np.int64))
        if e - b != count * np.dtype(DTYPES[t["dtype"]]).itemsize:
            fail(f"tensor {name}: {e - b} bytes for shape {t['shape']} of {t['dtype']}")
        spans.append((b, e, name))
    spans.sort()
    pos = 0
    for b, e, name in spans:
        if b != pos:
            fail(f"tensor {name} starts at {b}, expected {pos} (gap or overlap)")
        pos = e
    if pos != len(data):
        fail(f"tensors cover {pos} bytes of a {len(data)}-byte data section")

    want = expect["tensors"]
    if sorted(header) != sorted(want):
        fail(f"tensor names {sorted(header)} != expected {sorted(want)}")
    for name, w in want.items():
        t = header[name]
        if t["dtype"] != w["dtype"]:
            fail(f"tensor {name}: dtype {t['dtype']}, expected {w['dtype']}")
        if list(t["shape"]) != list(w["shape"]):
            fail(f"tensor {name}: shape {t['shape']}, expected {w['shape']}")
        b, e = t["data_offsets"]
        arr = np.frombuffer(data[b:e], dtype=DTYPES[t["dtype"]]).reshape(t["shape"])
        ref = np.array(w["values"], dtype=DTYPES[t["dtype"]]).reshape(w["shape"])
        if not np.array_equal(arr, ref):
            bad = np.flatnonzero(arr.ravel() != ref.ravel())
            i = int(bad[0])
            fail(f"tensor {name}: {bad.size} values differ, first at flat index {i}: "
                 f"{arr.ravel()[i]!r} != {ref.ravel()[i]!r}")
    if meta != expect.get("metadata", {}):
        fail(f"metadata {meta} != expected {expect.get('metadata', {})}")
    print(f"check_safetensors: {path}: {len(want)} tensors, {len(meta)} metadata keys agree")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__)
        sys.exit(2)
    main(sys.argv[1], sys.argv[2])
