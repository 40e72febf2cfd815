#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""PyTorch reference of the gridshield Decision Transformer and its safetensors format
(docs/dt.md#weights-file).

Importable (``from dt_model import DTConfig, DecisionTransformer``); never needed to build or
test the C++ library. The C++ forward (include/gridshield/dt/forward.hpp) and training code
must agree with this module, so keep the API and the parameter names stable.

Model, per timestep k of a window of K steps, tokens 3k, 3k+1, 3k+2 = (R_hat_k, s_k, a_k):
    tok = embed_{return,state,action}(x) + embed_timestep(t_k)      # [B, 3K, d]
    h   = dropout(embed_ln(tok))
    for each block:  h = h + dropout(c_proj(causal_mha(ln_1(h))))    # q,k,v = c_attn stacked
                     h = h + dropout(mlp.c_proj(gelu(mlp.c_fc(ln_2(h)))))
    h   = ln_f(h)
    actions_pred_k = [tanh](predict_action(h[:, 3k+1]))              # [B, K, A]
Attention: head j uses rows 32j..32j+31 (hs = d/n_head) of each of q, k, v; scale 1/sqrt(hs);
dropout on the attention probabilities. Dropout positions follow GPT-2 (embedding, attention
probabilities, both residual branches); all four use the same rate ``cfg.dropout``.

Safetensors: 8-byte little-endian header size N, N bytes of JSON header (padded with spaces
to a multiple of 8), then raw little-endian data. The config is stored as a JSON string under
``__metadata__["config"]``.
"""
from __future__ import annotations

import dataclasses
import json
import math
import struct
from dataclasses import dataclass, field
from typing import Dict, Optional, Tuple

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

__all__ = [
    "DTConfig", "DecisionTransformer", "save_safetensors", "load_safetensors",
    "save_model", "load_model", "NORM_NAMES",
]

NORM_NAMES = ("norm.state_mean", "norm.state_std", "norm.action_scale")


@dataclass
class DTConfig:
    """Hyper-parameters; the JSON keys of ``__metadata__["config"]`` (docs/dt.md#config-keys)."""
    state_dim: int = 708
    act_dim: int = 48
    n_layer: int = 6
    n_head: int = 8
    d_model: int = 256
    context: int = 32
    max_timestep: int = 4096
    activation: str = "gelu_tanh"     # "gelu_tanh" (GPT-2) or "gelu_erf" (nn.GELU default)
    action_tanh: bool = True
    layernorm_eps: float = 1e-5
    rtg_scale: float = 1.0
    target_return: float = 0.0
    dropout: float = 0.1               # training only; not written to the file

    JSON_KEYS = ("state_dim", "act_dim", "n_layer", "n_head", "d_model", "context",
                 "max_timestep", "activation", "action_tanh", "layernorm_eps", "rtg_scale",
                 "target_return")

    def to_json(self) -> str:
        return json.dumps({k: getattr(self, k) for k in self.JSON_KEYS}, separators=(",", ":"))

    @classmethod
    def from_json(cls, text: str, dropout: float = 0.0) -> "DTConfig":
        d = json.loads(text)
        kw = {k: d[k] for k in cls.JSON_KEYS if k in d}
        return cls(dropout=dropout, **kw)

    def validate(self) -> None:
        if self.d_model % self.n_head != 0:
            raise ValueError(f"d_model {self.d_model} not divisible by n_head {self.n_head}")
        if self.activation not in ("gelu_tanh", "gelu_erf"):
            raise ValueError(f"activation must be gelu_tanh or gelu_erf, got {self.activation}")


class CausalSelfAttention(nn.Module):
    def __init__(self, cfg: DTConfig):
        super().__init__()
        d = cfg.d_model
        self.n_head = cfg.n_head
        self.c_attn = nn.Linear(d, 3 * d)   # rows [0,d) = q, [d,2d) = k, [2d,3d) = v
        self.c_proj = nn.Linear(d, d)
        self.attn_drop = nn.Dropout(cfg.dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        B, T, C = x.shape
        hs = C // self.n_head
        q, k, v = self.c_attn(x).split(C, dim=2)
        q = q.view(B, T, self.n_head, hs).transpose(1, 2)      # [B, NH, T, hs]
        k = k.view(B, T, self.n_head, hs).transpose(1, 2)
        v = v.view(B, T, self.n_head, hs).transpose(1, 2)
        att = (q @ k.transpose(-2, -1)) * (1.0 / math.sqrt(hs))
        mask = torch.ones(T, T, dtype=torch.bool, device=x.device).tril()
        att = att.masked_fill(~mask, float("-inf"))
        att = self.attn_drop(F.softmax(att, dim=-1))
        y = (att @ v).transpose(1, 2).contiguous().view(B, T, C)
        return self.c_proj(y)


class MLP(nn.Module):
    def __init__(self, cfg: DTConfig):
        super().__init__()
        self.c_fc = nn.Linear(cfg.d_model, 4 * cfg.d_model)
        self.c_proj = nn.Linear(4 * cfg.d_model, cfg.d_model)
        self.approximate = "tanh" if cfg.activation == "gelu_tanh" else "none"

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.c_proj(F.gelu(self.c_fc(x), approximate=self.approximate))


class Block(nn.Module):
    def __init__(self, cfg: DTConfig):
        super().__init__()
        self.ln_1 = nn.LayerNorm(cfg.d_model, eps=cfg.layernorm_eps)
        self.attn = CausalSelfAttention(cfg)
        self.ln_2 = nn.LayerNorm(cfg.d_model, eps=cfg.layernorm_eps)
        self.mlp = MLP(cfg)
        self.drop = nn.Dropout(cfg.dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x + self.drop(self.attn(self.ln_1(x)))
        x = x + self.drop(self.mlp(self.ln_2(x)))
        return x


class DecisionTransformer(nn.Module):
    """The raw network: (rtg [B,K,1], states [B,K,S], actions [B,K,A], timesteps [B,K] long)
    -> actions_pred [B,K,A], the head at every state token. No normalisation inside."""

    def __init__(self, cfg: DTConfig):
        super().__init__()
        cfg.validate()
        self.cfg = cfg
        d = cfg.d_model
        self.embed_timestep = nn.Embedding(cfg.max_timestep, d)
        self.embed_return = nn.Linear(1, d)
        self.embed_state = nn.Linear(cfg.state_dim, d)
        self.embed_action = nn.Linear(cfg.act_dim, d)
        self.embed_ln = nn.LayerNorm(d, eps=cfg.layernorm_eps)
        self.drop = nn.Dropout(cfg.dropout)
        self.blocks = nn.ModuleList([Block(cfg) for _ in range(cfg.n_layer)])
        self.ln_f = nn.LayerNorm(d, eps=cfg.layernorm_eps)
        self.predict_action = nn.Linear(d, cfg.act_dim)

    def forward(self, rtg, states, actions, timesteps, return_layers: bool = False):
        B, K, _ = states.shape
        d = self.cfg.d_model
        te = self.embed_timestep(timesteps)                              # [B, K, d]
        r = self.embed_return(rtg) + te
        s = self.embed_state(states) + te
        a = self.embed_action(actions) + te
        h = torch.stack((r, s, a), dim=2).reshape(B, 3 * K, d)           # R,s,a interleaved
        h = self.drop(self.embed_ln(h))
        layers = [h]
        for blk in self.blocks:
            h = blk(h)
            layers.append(h)
        h = self.ln_f(h)
        layers.append(h)
        out = self.predict_action(h[:, 1::3])                            # state tokens 3k+1
        if self.cfg.action_tanh:
            out = torch.tanh(out)
        if return_layers:
            return out, layers   # [embed_ln out, block_0 out, ..., block_{L-1} out, ln_f out]
        return out


# ----------------------------------------------------------------------------------------
# safetensors, written by hand so the `safetensors` package is not needed.
_DTYPES = {
    "F32": np.float32, "F64": np.float64, "F16": np.float16, "I64": np.int64,
    "I32": np.int32, "I16": np.int16, "I8": np.int8, "U8": np.uint8, "BOOL": np.bool_,
}
_NAMES = {np.dtype(v).str: k for k, v in _DTYPES.items()}


def _to_numpy(t) -> np.ndarray:
    if isinstance(t, torch.Tensor):
        t = t.detach().cpu().numpy()
    return np.ascontiguousarray(t)


def save_safetensors(path: str, tensors: Dict[str, object],
                     metadata: Optional[Dict[str, str]] = None) -> None:
    """Write tensors (numpy arrays or torch tensors) in name order, little-endian."""
    header: Dict[str, object] = {}
    if metadata:
        header["__metadata__"] = {str(k): str(v) for k, v in metadata.items()}
    blobs = []
    offset = 0
    for name in sorted(tensors):
        arr = _to_numpy(tensors[name])
        arr = arr.astype(arr.dtype.newbyteorder("<"), copy=False)
        dt = _NAMES.get(arr.dtype.str)
        if dt is None:
            raise TypeError(f"{path}: tensor '{name}' has unsupported dtype {arr.dtype}")
        raw = arr.tobytes()
        header[name] = {"dtype": dt, "shape": list(arr.shape),
                        "data_offsets": [offset, offset + len(raw)]}
        blobs.append(raw)
        offset += len(raw)
    hb = json.dumps(header, separators=(",", ":")).encode()
    hb += b" " * ((8 - len(hb) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(hb)))
        f.write(hb)
        for b in blobs:
            f.write(b)


def load_safetensors(path: str) -> Tuple[Dict[str, np.ndarray], Dict[str, str]]:
    """Read every tensor as a numpy array; returns (tensors, metadata)."""
    with open(path, "rb") as f:
        data = f.read()
    (n,) = struct.unpack("<Q", data[:8])
    header = json.loads(data[8:8 + n])
    meta = header.pop("__metadata__", {}) or {}
    base = 8 + n
    out = {}
    for name, info in header.items():
        b, e = info["data_offsets"]
        dt = np.dtype(_DTYPES[info["dtype"]]).newbyteorder("<")
        out[name] = np.frombuffer(data[base + b:base + e], dtype=dt).reshape(info["shape"]).copy()
    return out, meta


def save_model(path: str, model: DecisionTransformer, norm: Optional[Dict[str, object]] = None,
               extra_metadata: Optional[Dict[str, str]] = None) -> None:
    """Weights (names: docs/dt.md#tensor-names) + optional norm.* tensors + config metadata."""
    tensors = {k: v.float() for k, v in model.state_dict().items()}
    for k, v in (norm or {}).items():
        if k not in NORM_NAMES:
            raise KeyError(f"unknown normalisation tensor {k}")
        tensors[k] = _to_numpy(v).astype(np.float32)
    meta = {"config": model.cfg.to_json()}
    meta.update(extra_metadata or {})
    save_safetensors(path, tensors, meta)


def load_model(path: str, dropout: float = 0.0):
    """Returns (model in eval mode, norm dict of numpy arrays, metadata)."""
    tensors, meta = load_safetensors(path)
    cfg = DTConfig.from_json(meta["config"], dropout=dropout)
    model = DecisionTransformer(cfg)
    norm = {k: tensors.pop(k) for k in NORM_NAMES if k in tensors}
    model.load_state_dict({k: torch.from_numpy(v) for k, v in tensors.items()}, strict=True)
    model.eval()
    return model, norm, meta


if __name__ == "__main__":
    import argparse
    ap = argparse.ArgumentParser(
        description="Write a randomly initialised DT (format of docs/dt.md#weights-file).")
    ap.add_argument("--out", required=True)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--config", default="{}", help="JSON overriding DTConfig fields")
    args = ap.parse_args()
    torch.manual_seed(args.seed)
    cfg = DTConfig(**json.loads(args.config))
    m = DecisionTransformer(cfg)
    save_model(args.out, m, extra_metadata={"seed": str(args.seed)})
    print(f"wrote {args.out}: {sum(p.numel() for p in m.parameters())} parameters")
