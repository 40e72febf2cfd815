#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Per-element c1 of the CVU's certified error for several relative shares (docs/verifiers.md#certified-error).

Reads the binary file `paper/cvu_error_fit --residuals FILE` writes and prints, for each --rel,
the distribution over elements of c1_k = max over samples (x >= 1 MW) of
(err_k - rel * sum_u |s_ku| |dP_u|) / x, flows and voltages apart, and the value of the elements
named with --watch.

  tools/cvu_error_forms.py FILE [--rel 0.1,0.5,1,1.5] [--watch "bus 127,line 11-23"]
                           [--oracle ac|dae] [--x LO,HI] [--load LO,HI] [--fit-only]

--oracle, --x (MW, the sample's x) and --load (its load_scale) keep only the samples they name;
--fit-only only the fit samples (not the held-out ones).

File layout (little endian): int32 ne, int32 nl, nl pairs of int32 (from, to bus, 0-based); then
per sample: int32 oracle, kind, fit; float64 load_scale, x, flow bound, voltage bound; then four
arrays of ne float64: residual, error, predicted change, sum_u |s_ku| |dP_u| (elements: from
ends, to ends, buses; NaN where out of service). No third-party modules.
"""
import argparse
import array
import math
import struct
import sys


def load(path, keep=None):
    b = open(path, "rb").read()
    if len(b) < 8:
        sys.exit(f"{path}: too short for a residuals file")
    ne, nl = struct.unpack_from("<ii", b, 0)
    if ne <= 0 or nl <= 0 or 8 + 8 * nl > len(b):
        sys.exit(f"{path}: bad header (ne {ne}, nl {nl})")
    ends = struct.unpack_from("<" + "ii" * nl, b, 8)
    off = 8 + 8 * nl
    rec = 12 + 32 + 8 * ne * 4
    if (len(b) - off) % rec:
        sys.exit(f"{path}: {len(b) - off} bytes of samples is not a multiple of {rec}")
    rows = []
    while off < len(b):
        oracle, kind, fit = struct.unpack_from("<iii", b, off)
        load_scale, x, _, _ = struct.unpack_from("<dddd", b, off + 12)
        if keep is None or keep(oracle, fit, load_scale, x):
            a = array.array("d")
            a.frombytes(b[off + 44:off + rec])
            rows.append((oracle, x, a))
        off += rec
    return ne, nl, ends, rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--rel", default="0.1,0.5,1,1.5")
    ap.add_argument("--watch", default="line 11-23,line 54-55,line 66-134,bus 127,bus 36,bus 24")
    ap.add_argument("--oracle", choices=["ac", "dae"], help="only this oracle's samples")
    ap.add_argument("--x", help="LO,HI: only samples with LO <= x <= HI (MW)")
    ap.add_argument("--load", help="LO,HI: only samples with LO <= load_scale <= HI")
    ap.add_argument("--fit-only", action="store_true", help="only the fit samples")
    o = ap.parse_args()

    def span(v):
        if v is None:
            return -math.inf, math.inf
        try:
            lo, hi = (float(t) for t in v.split(","))
        except ValueError:
            sys.exit(f"expected LO,HI, got '{v}'")
        return lo, hi

    xlo, xhi = span(o.x)
    llo, lhi = span(o.load)
    want = {None: None, "ac": 0, "dae": 1}[o.oracle]

    def keep(oracle, fit, load_scale, x):
        return ((want is None or oracle == want) and (fit or not o.fit_only) and
                xlo <= x <= xhi and llo <= load_scale <= lhi)

    ne, nl, ends, rows = load(o.file, keep)
    if not rows:
        sys.exit("no sample is selected")

    def name(e):
        if e < 2 * nl:
            k = e % nl
            return f"line {ends[2 * k] + 1}-{ends[2 * k + 1] + 1} {'from' if e < nl else 'to'}"
        return f"bus {e - 2 * nl + 1}"

    watch = [w.strip() for w in o.watch.split(",") if w.strip()]
    print(f"{len(rows)} samples, {ne} elements")
    print("| rel | flows c1_k median / p80 / max, MW/MW | voltages c1_k median / p80 / max, p.u./MW |")
    print("|---|---|---|")
    notes = []
    for rel in (float(v) for v in o.rel.split(",")):
        ck = [0.0] * ne
        for _, x, a in rows:
            if x < 1.0:
                continue
            for e in range(ne):
                err = a[ne + e]
                if math.isnan(err):
                    continue
                r = (err - rel * a[3 * ne + e]) / x
                if r > ck[e]:
                    ck[e] = r
        def q(v, p):
            return v[min(len(v) - 1, int(p * len(v)))]
        fl, vo = sorted(ck[:2 * nl]), sorted(ck[2 * nl:])
        print(f"| {rel:g} | {q(fl, .5):.2g} / {q(fl, .8):.3g} / {fl[-1]:.3g} | "
              f"{q(vo, .5):.2g} / {q(vo, .8):.2g} / {vo[-1]:.3g} |")
        hit = [f"{name(e)} {ck[e]:.3g}" for e in range(ne)
               if any(name(e) == w or name(e).startswith(w + " ") for w in watch)]
        notes.append(f"rel {rel:g}: " + ", ".join(hit))
    print()
    for n in notes:
        print(n)


if __name__ == "__main__":
    main()
