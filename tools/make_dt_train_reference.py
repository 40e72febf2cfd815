#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""Golden for the C++ Decision Transformer trainer (tests/reference/test_dt_train_reference.cpp).

Trains the small golden model (2 layers, d=32, K=8, dropout 0) for 10 AdamW steps in float64
with PyTorch, from initial weights and batches that are written alongside, and records the
loss, the global gradient norm of every step, every gradient tensor of step 0 and the final
weights. The training recipe is the one of include/gridshield/dt/train/trainer.hpp:

  loss  = mean((pred - target)^2) + lambda_ramp * mean(pred^2)      (pred = head output)
  clip  = torch.nn.utils.clip_grad_norm_(params, grad_clip)
  optim = torch.optim.AdamW(lr, betas=(0.9, 0.999), eps=1e-8, weight_decay=wd) with
          weight decay only on the nn.Linear weight matrices (no decay on biases, LayerNorm
          parameters or the timestep embedding).

Usage: python3 tools/make_dt_train_reference.py [--out tests/data/dt_train]
Writes init.safetensors (F32 weights + config), batches.safetensors (F32/I64 inputs) and
reference.safetensors (F64 results). Header metadata: magic, version, seed, git commit.
"""
import argparse
import json
import os
import subprocess
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from dt_model import DTConfig, DecisionTransformer, save_safetensors  # noqa: E402

MAGIC = "gridshield-dt-train-reference"
VERSION = "1"
SEED = 20240613
STEPS = 10
BATCH = 6
HYPER = {"lr": 1e-3, "weight_decay": 0.01, "beta1": 0.9, "beta2": 0.999, "eps": 1e-8,
         "lambda_ramp": 0.1, "grad_clip": 0.25, "dropout": 0.0}


def git_commit() -> str:
    try:
        return subprocess.check_output(["git", "rev-parse", "HEAD"], text=True,
                                       cwd=os.path.dirname(os.path.abspath(__file__))).strip()
    except Exception:  # noqa: BLE001
        return "unknown"


def decayed(name: str) -> bool:
    """nn.Linear weight matrices only (the C++ TensorSlot::decay rule)."""
    return name.endswith(".weight") and "ln" not in name.split(".")[-2] and \
        not name.startswith("embed_timestep")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "..", "tests",
                                                  "data", "dt_train"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    torch.manual_seed(SEED)
    rng = np.random.default_rng(SEED)
    cfg = DTConfig(state_dim=12, act_dim=4, n_layer=2, n_head=4, d_model=32, context=8,
                   max_timestep=32, activation="gelu_tanh", action_tanh=True, dropout=0.0)
    model = DecisionTransformer(cfg)
    # init rounded to float32 so the C++ side starts from exactly the same numbers
    init = {k: v.detach().float().clone() for k, v in model.state_dict().items()}
    model = model.double()
    model.load_state_dict({k: v.double() for k, v in init.items()})
    K, S, A = cfg.context, cfg.state_dim, cfg.act_dim
    rtg = rng.standard_normal((STEPS, BATCH, K, 1)).astype(np.float32)
    states = rng.standard_normal((STEPS, BATCH, K, S)).astype(np.float32)
    actions = (0.5 * rng.standard_normal((STEPS, BATCH, K, A))).astype(np.float32)
    targets = (0.5 * rng.standard_normal((STEPS, BATCH, K, A))).astype(np.float32)
    timesteps = rng.integers(0, cfg.max_timestep, size=(STEPS, BATCH, K)).astype(np.int64)

    names = [n for n, _ in model.named_parameters()]
    params = dict(model.named_parameters())
    groups = [{"params": [params[n] for n in names if decayed(n)],
               "weight_decay": HYPER["weight_decay"]},
              {"params": [params[n] for n in names if not decayed(n)], "weight_decay": 0.0}]
    opt = torch.optim.AdamW(groups, lr=HYPER["lr"], betas=(HYPER["beta1"], HYPER["beta2"]),
                            eps=HYPER["eps"])
    losses, norms, grad0 = [], [], {}
    for step in range(STEPS):
        t = lambda a: torch.from_numpy(a[step]).double()  # noqa: E731
        pred = model(t(rtg), t(states), t(actions), torch.from_numpy(timesteps[step]))
        tgt = t(targets)
        loss = ((pred - tgt) ** 2).mean() + HYPER["lambda_ramp"] * (pred ** 2).mean()
        opt.zero_grad()
        loss.backward()
        if step == 0:
            grad0 = {n: params[n].grad.detach().clone() for n in names}
        norm = torch.nn.utils.clip_grad_norm_(model.parameters(), HYPER["grad_clip"])
        opt.step()
        losses.append(loss.item())
        norms.append(float(norm))
    print("losses", ["%.6f" % v for v in losses])
    print("grad norms (clip %.2f)" % HYPER["grad_clip"], ["%.3f" % v for v in norms])
    meta = {"magic": MAGIC, "version": VERSION, "seed": str(SEED), "commit": git_commit(),
            "generator": "tools/make_dt_train_reference.py", "hyper": json.dumps(HYPER),
            "steps": str(STEPS), "batch": str(BATCH)}
    save_safetensors(os.path.join(args.out, "init.safetensors"), init,
                     {"config": cfg.to_json(), **meta})
    save_safetensors(os.path.join(args.out, "batches.safetensors"),
                     {"returns_to_go": rtg, "states": states, "actions": actions,
                      "targets": targets, "timesteps": timesteps}, meta)
    ref = {"losses": np.array(losses), "grad_norms": np.array(norms)}
    for n in names:
        ref["final." + n] = params[n].detach().numpy()
        ref["grad0." + n] = grad0[n].numpy()
    save_safetensors(os.path.join(args.out, "reference.safetensors"), ref, meta)
    print("wrote", args.out)


if __name__ == "__main__":
    main()
