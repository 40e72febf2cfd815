#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""PyTorch side-by-side timing of one Decision Transformer decision (compare with dt_latency).

Builds the model of docs/dt.md of tools/dt_model.py (paper size unless --config), in eval mode with
dropout off, traces it with TorchScript, pins torch to --threads threads (default 1) and times
one forward pass over a random window of --context steps, batch 1, after warm-up. Prints one
JSON object with median_ms, p99_ms, min_ms, gflops, cpu_median_ms and the BLAS library torch
loaded — the same fields as dt_latency, so the two can be quoted as a ratio.

The BLAS matters (Debian's default netlib BLAS is ~30x slower than OpenBLAS). The fair setup
used for the README figures, without changing the system's BLAS alternative:
    apt-get download libopenblas0-openmp && dpkg-deb -x libopenblas0-openmp_*.deb /tmp/ob
    mkdir -p /tmp/ob/lib && for f in libblas.so.3 liblapack.so.3 libopenblas.so.0; do
      ln -sf /tmp/ob/usr/lib/x86_64-linux-gnu/openblas-openmp/$f /tmp/ob/lib/$f; done
    OPENBLAS_CORETYPE=SkylakeX LD_LIBRARY_PATH=/tmp/ob/lib /usr/bin/python3 tools/bench_torch_dt.py
(OPENBLAS_CORETYPE=SkylakeX overrides this workplace's Haswell default for the benchmark only:
OpenBLAS 0.3.21 does not recognise Zen 5 and would otherwise pick AVX2 kernels.)

--save-model/--save-window write the model and window in the dt_infer format, so
    dt_infer --model M --input W --out O   and   --check O
verify that C++ and PyTorch compute the same actions at this size.
"""
import argparse
import json
import os
import sys
import time

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from dt_model import DTConfig, DecisionTransformer, load_safetensors, save_model, save_safetensors  # noqa: E402


def flops(cfg: DTConfig, K: int) -> float:
    """Same count as gridshield::dt::forward_flops (multiply-add = 2)."""
    T, d = 3.0 * K, float(cfg.d_model)
    f = 2.0 * K * d * (cfg.state_dim + cfg.act_dim + 1)
    f += cfg.n_layer * (2.0 * T * d * 12 * d + 4.0 * T * T * d)
    return f + 2.0 * K * d * cfg.act_dim


def blas_library() -> str:
    try:
        with open("/proc/self/maps") as m:
            libs = {line.split()[-1] for line in m if "blas" in line.lower()}
        return ",".join(sorted(libs)) or "unknown"
    except OSError:
        return "unknown"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--context", type=int, default=32)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--iters", type=int, default=1000)
    ap.add_argument("--warmup", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--config", default="{}", help="JSON overriding DTConfig fields")
    ap.add_argument("--no-trace", action="store_true", help="time eager mode instead")
    ap.add_argument("--save-model")
    ap.add_argument("--save-window")
    ap.add_argument("--check", help="dt_infer output to compare with (needs --save-window's window)")
    args = ap.parse_args()

    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    cfg = DTConfig(**{**json.loads(args.config), "dropout": 0.0})
    model = DecisionTransformer(cfg).eval()
    K = args.context
    g = torch.Generator().manual_seed(args.seed + 1)
    rtg = torch.randn(1, K, 1, generator=g)
    states = torch.randn(1, K, cfg.state_dim, generator=g)
    actions = torch.tanh(torch.randn(1, K, cfg.act_dim, generator=g))
    timesteps = (100 + torch.arange(K)).clamp(max=cfg.max_timestep - 1)[None].long()

    if args.save_model:
        save_model(args.save_model, model, extra_metadata={"seed": str(args.seed),
                                                           "generator": "tools/bench_torch_dt.py"})
    if args.save_window:
        save_safetensors(args.save_window, {"returns_to_go": rtg[0], "states": states[0],
                                            "actions": actions[0], "timesteps": timesteps[0]})
    with torch.no_grad():
        ref = model(rtg, states, actions, timesteps)[0].numpy()
        if args.check:
            got, _ = load_safetensors(args.check)
            diff = np.abs(got["actions_pred"] - ref)
            rel = diff / np.maximum(1.0, np.abs(ref))
            print(json.dumps({"check": args.check, "max_abs_diff": float(diff.max()),
                              "max_scaled_diff": float(rel.max())}))
        fn = model if args.no_trace else torch.jit.trace(model, (rtg, states, actions, timesteps))
        for _ in range(args.warmup):
            fn(rtg, states, actions, timesteps)
        wall, cpu = [], []
        for _ in range(args.iters):
            c0, t0 = time.thread_time_ns(), time.perf_counter_ns()
            fn(rtg, states, actions, timesteps)
            wall.append((time.perf_counter_ns() - t0) * 1e-6)
            cpu.append((time.thread_time_ns() - c0) * 1e-6)
    wall.sort()
    cpu.sort()
    med = wall[len(wall) // 2]
    print(json.dumps({
        "impl": "pytorch-" + ("eager" if args.no_trace else "torchscript"),
        "torch": torch.__version__, "threads": args.threads, "context": K, "iters": args.iters,
        "median_ms": round(med, 4), "p99_ms": round(wall[min(len(wall) - 1, len(wall) * 99 // 100)], 4),
        "min_ms": round(wall[0], 4), "gflops": round(flops(cfg, K) * 1e-6 / med, 2),
        "cpu_median_ms": round(cpu[len(cpu) // 2], 4), "blas": blas_library(),
        "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE", "")}))


if __name__ == "__main__":
    main()
