#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Reproduces the shipped Decision Transformers of models/dt/ from nothing: the 10 % dataset
# (1.2 h of the behaviour data of docs/dataset.md#behaviour, seed 42) and both variants, paper size
# (6 layers, 8 heads, d = 256, K = 32). The exact commands and budgets of the committed checkpoints
# are in each model_card.json ("training.command"); this script runs the same ones.
#
#   models/dt/train.sh [OUT_DIR]      (default: out/dt; copy OUT_DIR/<variant>/ over
#                                      models/dt/<variant>/ to ship)
# Needs the examples built with HDF5: cmake --build build --target gen_dataset train_dt
# Time on the 2-core development machine: dataset ~20 s; each variant runs to its
# --max-minutes budget (the committed ones were trained while other builds shared the cores).
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:-out/dt}"
bin="${GRIDSHIELD_BUILD_DIR:-build}/bin"
mkdir -p "$out"
data="$out/npcc_10pct.h5"
# OU noise of 0.5 % of rating per normalised unit (--ou-kappa 0.005), not the generator's 5 %
# default: at 5 % the per-step deltas are ~92 % unpredictable OU innovation and a paper-size DT
# trained for an hour predicted no better than "no change" (see models/dt/README.md).
[[ -f $data ]] || "$bin/gen_dataset" --hours 1.2 --seed 42 --ou-kappa 0.005 --out "$data" \
  --csv "$out/npcc_10pct_episodes.csv"
"$bin/train_dt" --data "$data" --out "$out/delta" --threads 2 --batch 64 --max-steps 100 \
  --val-max 1024 --warmup 50 --max-minutes 44 --patience 8 --seed 1
"$bin/train_dt" --data "$data" --out "$out/absolute" --action-mode absolute --threads 1 \
  --batch 64 --max-steps 50 --val-max 512 --warmup 50 --max-minutes 42 --patience 8 --seed 2
# Optional (GRIDSHIELD_DT_RESIDUAL=1): the formulation of docs/dt.md#formulation, a compact DT
# that corrects the tuned AGC per area (not shipped; trained here for comparison). Uses the
# dataset's reference_actions, or computes them with --reference-agc when the file has none.
if [[ ${GRIDSHIELD_DT_RESIDUAL:-0} == 1 ]]; then
  "$bin/train_dt" --data "$data" --out "$out/residual" --action-space area_residual \
    --state-features compact --reference-agc --action-scaling quantile --loss huber \
    --lr-schedule cosine --zero-init-head --prompt held-out --no-action-tanh --layers 3 \
    --heads 4 --d-model 128 --context 32 --lr 1e-3 --warmup 50 --threads 2 --batch 64 \
    --max-steps 200 --val-max 1024 --max-minutes 30 --patience 8 --seed 3 --closed-loop 6
fi
echo "trained into $out/{delta,absolute}; copy model.safetensors, model_card.json, loss_curve.* to models/dt/<variant>/"
