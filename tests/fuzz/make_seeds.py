#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
# Writes the fuzz seed corpora in tests/fuzz/corpus/ from models/npcc140 (cut-down RAW and DYR
# cases) and hand-built safetensors/JSON inputs, valid and malformed. Run from the repo root:
#   python3 tests/fuzz/make_seeds.py
import json
import os
import struct

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CORPUS = os.path.join(ROOT, "tests", "fuzz", "corpus")
RAW = os.path.join(ROOT, "models", "npcc140", "npcc.raw")
DYR = os.path.join(ROOT, "models", "npcc140", "npcc_full.dyr")


def write(target, name, data):
    d = os.path.join(CORPUS, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def cut_raw(keep, slack):
    """The NPCC RAW restricted to buses `keep` (records touching other buses dropped)."""
    lines = open(RAW).read().splitlines()
    out = lines[:3]
    i = 3
    section = 0
    while i < len(lines):
        line = lines[i]
        if line.strip().startswith("Q"):
            out.append(line)
            break
        if line.lstrip().startswith("0 /") or line.strip() == "0":
            out.append(line)
            section += 1
            i += 1
            continue
        f = [x.strip() for x in line.split(",")]
        if section == 0:  # bus
            if int(f[0]) in keep:
                if int(f[0]) == slack:
                    f3 = line.split(",")
                    f3[3] = "3"
                    line = ",".join(f3)
                elif int(f[3]) == 3:
                    f3 = line.split(",")
                    f3[3] = "1"
                    line = ",".join(f3)
                out.append(line)
        elif section in (1, 2, 3):  # load, fixed shunt, generator
            if int(f[0]) in keep:
                out.append(line)
        elif section == 4:  # branch
            if int(f[0]) in keep and abs(int(f[1])) in keep:
                out.append(line)
        elif section == 5:  # two-winding transformer: 4 lines (k = 0)
            rec = lines[i:i + 4]
            if int(f[0]) in keep and int(f[1]) in keep:
                out.extend(rec)
            i += 4
            continue
        else:
            out.append(line)
        i += 1
    return "\n".join(out) + "\n"


def raw_seeds():
    small = cut_raw({1, 2, 3, 4, 21, 33, 34}, slack=21)
    write("raw", "small_valid.raw", small)
    write("raw", "tiny_valid.raw", cut_raw({1, 21}, slack=21))
    lines = small.splitlines()
    write("raw", "truncated_mid_record.raw", "\n".join(lines[:6]) + "\n    5,'X', 34")
    write("raw", "no_terminator.raw", "\n".join(l for l in lines if not l.startswith("Q")))
    write("raw", "header_only.raw", "\n".join(lines[:3]) + "\n")
    write("raw", "bad_number.raw", small.replace("1.01517", "1.0x517", 1))
    write("raw", "huge_bus_number.raw", small.replace("     1,'MILLSTONE", "99999999999,'MILLSTONE", 1))
    write("raw", "nan_value.raw", small.replace("1.01517", "nan", 1))
    write("raw", "unterminated_quote.raw", small.replace("'MILLSTONE PT'", "'MILLSTONE PT", 1))
    write("raw", "branch_to_missing_bus.raw",
          small.replace(" 0 /End of Branch data", "     1,   777,'1 ', 4.0E-4, 4.3E-3, 0.07,0,0,0,0,0,0,0,1,2,0,1,1.0\n 0 /End of Branch data", 1))
    write("raw", "empty.raw", "")
    # Revisions 34 and 35 (system-wide data, switching devices, moved fields): the hand-made
    # case4s, and case4_v34 with a closed breaker so that the switching-device reader has a
    # record.
    v34 = open(os.path.join(ROOT, "tests", "data", "power", "case4_v34.raw")).read()
    write("raw", "v34_case4.raw", v34)
    write("raw", "v35_case4.raw",
          open(os.path.join(ROOT, "tests", "data", "power", "case4_v35.raw")).read())
    write("raw", "v34_breaker.raw", v34.replace(
        "0 / END OF SYSTEM SWITCHING DEVICE DATA",
        "     2,     3,'@1', 1.0E-4, 800,800,800,0,0,0,0,0,0,0,0,0, 1, 1, 2, 2,'BRK'\n"
        "0 / END OF SYSTEM SWITCHING DEVICE DATA", 1))


def cut_dyr(buses):
    recs, cur = [], ""
    for line in open(DYR).read().splitlines():
        cur += line + "\n"
        if line.rstrip().endswith("/"):
            recs.append(cur)
            cur = ""
    keep = [r for r in recs if int(r.split()[0]) in buses]
    return "".join(keep)


def dyr_seeds():
    small = cut_dyr({21, 22, 23, 33, 34, 78})
    write("dyr", "small_valid.dyr", small)
    kinds = {}
    for r in cut_dyr(set(range(1, 141))).split("/\n"):
        if r.strip():
            kinds.setdefault(r.split()[1], r + "/\n")
    write("dyr", "one_of_each_model.dyr", "".join(kinds.values()))
    first = small.split("/\n")[0] + "/\n"
    write("dyr", "missing_slash.dyr", first.replace("/", ""))
    write("dyr", "too_few_params.dyr", " ".join(first.split()[:6]) + " /\n")
    write("dyr", "unknown_model.dyr", first.replace("'GENROU'", "'GENXYZ'"))
    write("dyr", "bad_number.dyr", first.replace("0.35000", "0.3.5", 1))
    write("dyr", "zero_time_constants.dyr", first.replace("5.7000", "0.0", 1))
    write("dyr", "unterminated_quote.dyr", first.replace("'GENROU'", "'GENROU", 1))
    write("dyr", "empty.dyr", "")


def safetensors(tensors, metadata=None, header_pad=b""):
    """tensors: list of (name, dtype, shape, bytes)."""
    hdr, blob = {}, b""
    if metadata is not None:
        hdr["__metadata__"] = metadata
    for name, dtype, shape, data in tensors:
        hdr[name] = {"dtype": dtype, "shape": shape, "data_offsets": [len(blob), len(blob) + len(data)]}
        blob += data
    h = json.dumps(hdr, separators=(",", ":")).encode() + header_pad
    return struct.pack("<Q", len(h)) + h + blob


def with_header(hdr, blob):
    h = json.dumps(hdr, separators=(",", ":")).encode()
    return struct.pack("<Q", len(h)) + h + blob


def f32(*v):
    return struct.pack("<%df" % len(v), *v)


def st_seeds():
    cfg = {"state_dim": 3, "act_dim": 2, "n_layer": 1, "n_head": 1, "d_model": 4, "context": 2,
           "max_timestep": 8, "activation": "gelu_tanh", "action_tanh": True,
           "layernorm_eps": 1e-5, "rtg_scale": 1.0, "target_return": 0.0}
    meta = {"config": json.dumps(cfg)}
    w = ("embed_state.weight", "F32", [4, 3], f32(*range(12)))
    b = ("embed_state.bias", "F32", [4], f32(1, 2, 3, 4))
    write("safetensors", "valid_two_tensors.safetensors", safetensors([w, b], meta))
    write("safetensors", "valid_padded_header.safetensors", safetensors([w, b], meta, b"    "))
    write("safetensors", "valid_i64.safetensors",
          safetensors([("timesteps", "I64", [2], struct.pack("<2q", 0, 1))]))
    write("safetensors", "valid_empty.safetensors", safetensors([]))
    good = safetensors([w, b], meta)
    write("safetensors", "truncated_data.safetensors", good[:-5])
    write("safetensors", "truncated_header.safetensors", good[:20])
    write("safetensors", "header_size_huge.safetensors", struct.pack("<Q", 1 << 62) + good[8:])
    def entry(dtype, shape, b, e):
        return {"dtype": dtype, "shape": shape, "data_offsets": [b, e]}
    two = f32(1, 2)
    write("safetensors", "offsets_out_of_range.safetensors", with_header({"x": entry("F32", [2], 0, 9999)}, two))
    write("safetensors", "offsets_reversed.safetensors", with_header({"x": entry("F32", [2], 8, 0)}, two))
    write("safetensors", "offsets_overlap.safetensors",
          with_header({"x": entry("F32", [2], 0, 8), "y": entry("F32", [1], 4, 8)}, two))
    write("safetensors", "offsets_negative.safetensors", with_header({"x": entry("F32", [2], -8, 0)}, two))
    write("safetensors", "shape_mismatch.safetensors", with_header({"x": entry("F32", [3], 0, 8)}, two))
    write("safetensors", "shape_overflow.safetensors",
          with_header({"x": entry("F32", [4611686018427387904, 4], 0, 8)}, two))
    write("safetensors", "shape_wraps_to_size.safetensors",
          with_header({"x": entry("F32", [2**62 + 2, 4], 0, 8)}, two))
    write("safetensors", "negative_dim.safetensors", with_header({"x": entry("F32", [-2], 0, 8)}, two))
    write("safetensors", "float_dim.safetensors", with_header({"x": entry("F32", [2.0], 0, 8)}, two))
    write("safetensors", "scalar.safetensors", with_header({"x": entry("F32", [], 0, 4)}, f32(1)))
    write("safetensors", "wrong_dtype.safetensors",
          safetensors([("x", "F16", [4], f32(1, 2))]))
    write("safetensors", "header_not_json.safetensors", struct.pack("<Q", 5) + b"{abc]")
    write("safetensors", "header_is_array.safetensors", struct.pack("<Q", 2) + b"[]")
    write("safetensors", "metadata_not_string.safetensors",
          safetensors([w], {"config": 5}))
    bad_cfg = dict(cfg, n_head=3)
    write("safetensors", "config_inconsistent.safetensors",
          safetensors([w], {"config": json.dumps(bad_cfg)}))
    flipped = bytearray(good)
    flipped[30] ^= 0x10
    write("safetensors", "bitflip_header.safetensors", bytes(flipped))
    write("safetensors", "empty.safetensors", b"")
    # A complete, loadable tiny Decision Transformer (names of docs/dt.md#tensor-names and PyTorch
    # shapes), so the fuzzer starts from a file that reaches the end of dt::Weights::from_file.
    S, A, C, T = 3, 2, 4, 8
    shapes = [("embed_timestep.weight", [T, C]), ("embed_return.weight", [C, 1]),
              ("embed_return.bias", [C]), ("embed_state.weight", [C, S]), ("embed_state.bias", [C]),
              ("embed_action.weight", [C, A]), ("embed_action.bias", [C]),
              ("embed_ln.weight", [C]), ("embed_ln.bias", [C])]
    for blk in ["blocks.0."]:
        shapes += [(blk + "ln_1.weight", [C]), (blk + "ln_1.bias", [C]),
                   (blk + "attn.c_attn.weight", [3 * C, C]), (blk + "attn.c_attn.bias", [3 * C]),
                   (blk + "attn.c_proj.weight", [C, C]), (blk + "attn.c_proj.bias", [C]),
                   (blk + "ln_2.weight", [C]), (blk + "ln_2.bias", [C]),
                   (blk + "mlp.c_fc.weight", [4 * C, C]), (blk + "mlp.c_fc.bias", [4 * C]),
                   (blk + "mlp.c_proj.weight", [C, 4 * C]), (blk + "mlp.c_proj.bias", [C])]
    shapes += [("ln_f.weight", [C]), ("ln_f.bias", [C]), ("predict_action.weight", [A, C]),
               ("predict_action.bias", [A]), ("norm.state_mean", [S]), ("norm.state_std", [S]),
               ("norm.action_scale", [A])]
    tensors = []
    for k, (name, shape) in enumerate(shapes):
        n = 1
        for d in shape:
            n *= d
        vals = [1.0 if name.startswith("norm.state_std") or name.startswith("norm.action_scale")
                else ((i * 7 + k * 3) % 11 - 5) / 50.0 for i in range(n)]
        tensors.append((name, "F32", shape, f32(*vals)))
    write("safetensors", "valid_tiny_model.safetensors", safetensors(tensors, meta))
    # Regressions (fuzz_safetensors, 2026-12-13): a header-only file whose config claims a huge
    # model made Weights::from_file allocate from the config before reading any tensor.
    write("safetensors", "regress_config_d_model_2e40.safetensors",
          safetensors([], {"config": json.dumps(dict(cfg, d_model=2**40))}))
    write("safetensors", "regress_config_max_timestep_2e33.safetensors",
          safetensors([], {"config": json.dumps(dict(cfg, max_timestep=2**33))}))


def json_seeds():
    cfg = {"state_dim": 708, "act_dim": 48, "n_layer": 6, "n_head": 8, "d_model": 256,
           "context": 32, "max_timestep": 4096, "activation": "gelu_tanh", "action_tanh": True,
           "layernorm_eps": 1e-5, "rtg_scale": 1000.0, "target_return": -50.0}
    write("json", "dt_config.json", json.dumps(cfg))
    write("json", "dt_config_erf.json", json.dumps(dict(cfg, activation="gelu_erf", action_tanh=False)))
    write("json", "wrong_types.json", json.dumps(dict(cfg, n_layer="six", d_model=256.5)))
    write("json", "negative_dims.json", json.dumps(dict(cfg, state_dim=-1, context=0)))
    write("json", "huge_dims.json", json.dumps(dict(cfg, d_model=2**40, max_timestep=2**62)))
    write("json", "missing_fields.json", json.dumps({"state_dim": 708}))
    write("json", "nested_deep.json", "[" * 200 + "]" * 200)
    write("json", "not_object.json", "[1,2,3]")
    write("json", "truncated.json", json.dumps(cfg)[:40])
    write("json", "nan_literal.json", json.dumps(cfg).replace("1e-05", "NaN"))
    write("json", "unicode.json", '{"activation":"gelu\\u0000tanh","x":"\\ud800"}')


if __name__ == "__main__":
    raw_seeds()
    dyr_seeds()
    st_seeds()
    json_seeds()
    for t in sorted(os.listdir(CORPUS)):
        print(t, len(os.listdir(os.path.join(CORPUS, t))), "seeds")
