#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""Writes the Decision Transformer goldens of tests/data/dt/ from the PyTorch reference.

For each GELU variant it writes three safetensors files:
  dt_<act>_model.safetensors   weights + norm.* + config metadata (loadable by dt::Weights::load)
  dt_<act>_window.safetensors  returns_to_go [K,1], states [K,S], actions [K,A], timesteps [K] I64
                               (the dt_infer input format)
  dt_<act>_expected.safetensors  layer.0 (embed_ln out), layer.{1..L} (block outputs),
                               layer.{L+1} (ln_f out), each [3K, d], and actions_pred [K, A]
The expected values are computed in float64 from the float32 weights and inputs, then rounded
to float32, so they are the truth the C++ float32 forward is measured against.
Every file carries metadata format_version, seed, generator (the command to regenerate).

Regenerate:  /usr/bin/python3 tools/make_dt_reference.py --out tests/data/dt
"""
import argparse
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from dt_model import DTConfig, DecisionTransformer, save_model, save_safetensors  # noqa: E402

FORMAT_VERSION = "1"
GENERATOR = "/usr/bin/python3 tools/make_dt_reference.py --out tests/data/dt"


def make(act: str, seed: int, out_dir: str) -> None:
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    cfg = DTConfig(state_dim=7, act_dim=3, n_layer=2, n_head=4, d_model=32, context=8,
                   max_timestep=64, activation=act, action_tanh=True, layernorm_eps=1e-5,
                   rtg_scale=100.0, target_return=-12.5, dropout=0.0)
    model = DecisionTransformer(cfg)
    with torch.no_grad():
        # Non-trivial LayerNorm gains and shifts so a swapped weight/bias cannot pass.
        for name, p in model.named_parameters():
            if ("ln" in name) and name.endswith("weight"):
                p.copy_(1.0 + 0.2 * torch.randn_like(p))
            elif ("ln" in name) and name.endswith("bias"):
                p.copy_(0.1 * torch.randn_like(p))
            elif name.endswith("bias"):
                p.copy_(0.05 * torch.randn_like(p))
    model.eval()
    K, S, A = cfg.context, cfg.state_dim, cfg.act_dim
    rtg = rng.normal(0.0, 1.0, (K, 1)).astype(np.float32)
    states = rng.normal(0.0, 1.0, (K, S)).astype(np.float32)
    actions = rng.uniform(-1.0, 1.0, (K, A)).astype(np.float32)
    t0 = int(rng.integers(0, cfg.max_timestep - K))
    timesteps = (t0 + np.arange(K)).astype(np.int64)
    norm = {
        "norm.state_mean": rng.normal(0.0, 1.0, S).astype(np.float32),
        "norm.state_std": rng.uniform(0.5, 2.0, S).astype(np.float32),
        "norm.action_scale": rng.uniform(0.5, 2.0, A).astype(np.float32),
    }
    meta = {"format_version": FORMAT_VERSION, "seed": str(seed), "generator": GENERATOR,
            "torch_version": torch.__version__}

    base = os.path.join(out_dir, f"dt_{act}")
    save_model(base + "_model.safetensors", model, norm=norm, extra_metadata=meta)
    save_safetensors(base + "_window.safetensors",
                     {"returns_to_go": rtg, "states": states, "actions": actions,
                      "timesteps": timesteps}, meta)

    m64 = model.double()
    with torch.no_grad():
        out, layers = m64(torch.from_numpy(rtg).double()[None], torch.from_numpy(states).double()[None],
                          torch.from_numpy(actions).double()[None], torch.from_numpy(timesteps)[None],
                          return_layers=True)
    exp = {"actions_pred": out[0].float()}
    for i, h in enumerate(layers):
        exp[f"layer.{i}"] = h[0].float()
    save_safetensors(base + "_expected.safetensors", exp, meta)
    print(f"wrote {base}_{{model,window,expected}}.safetensors  (|actions_pred| max "
          f"{out.abs().max().item():.3f})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--out", default="tests/data/dt")
    ap.add_argument("--seed", type=int, default=1234)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    torch.set_num_threads(1)
    make("gelu_tanh", args.seed, args.out)
    make("gelu_erf", args.seed + 1, args.out)


if __name__ == "__main__":
    main()
