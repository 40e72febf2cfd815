#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Reproduces the shipped Decision Transformers of models/dt/ from nothing. The exact commands and
# budgets of the committed checkpoints are in each model_card.json ("training.command"); this
# script runs the same ones.
#   delta, absolute: the paper's formulation and size (6 layers, 8 heads, d = 256, K = 32) on the
#     10 % dataset (1.2 h of the behaviour data of docs/dataset.md#behaviour, seed 42);
#   residual: the compact level residual on the tuned AGC (docs/dt.md#level-residual: 3 layers,
#     4 heads, d = 128, K = 32, compact features, relative return-to-go, a churn penalty of 10,
#     checkpoint chosen on closed-loop control on both plant variants) on the 200,000-step expert
#     mix (MPC, LQR for ACE, tuned AGC), half of its episodes on the physical-inertia variant
#     (docs/dt.md#sixth-measurement-both-plant-variants-in-the-data);
#   residual_paper: the same recipe at the paper's size (6 layers, 8 heads, d = 256), on two
#     threads (docs/dt.md#seventh-measurement-the-paper-size-with-the-same-recipe). Not in the
#     default list: it is reported beside the compact model, not used by the main job.
#
#   models/dt/train.sh [OUT_DIR [VARIANT...]]   (default: out/dt, all three variants; copy
#                                                OUT_DIR/<variant>/ over models/dt/<variant>/)
# Needs the examples built with HDF5 (delta, absolute): cmake --build build --target gen_dataset
# train_dt. Time on the 2-core development machine (-O3 build): the 10 % dataset ~20 s, delta and
# absolute each their --max-minutes budget (44 and 42 min); the mix dataset ~2 min on two threads,
# residual 14 min on one thread (14 epochs, no budget: the same steps on any machine; 856 s),
# residual_paper 51 min on two threads (3,035 s).
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:-out/dt}"
shift || true
variants=("$@")
[[ ${#variants[@]} -gt 0 ]] || variants=(delta absolute residual)
bin="${GRIDSHIELD_BUILD_DIR:-build}/bin"
mkdir -p "$out"
for v in "${variants[@]}"; do
  case $v in
    delta | absolute)
      data="$out/npcc_10pct.h5"
      # OU noise of 0.5 % of rating per normalised unit (--ou-kappa 0.005), not the generator's
      # 5 % default: at 5 % the per-step deltas are ~92 % unpredictable OU innovation and a
      # paper-size DT trained for an hour predicted no better than "no change"
      # (models/dt/README.md).
      [[ -f $data ]] || "$bin/gen_dataset" --hours 1.2 --seed 42 --ou-kappa 0.005 --out "$data" \
        --csv "$out/npcc_10pct_episodes.csv"
      if [[ $v == delta ]]; then
        "$bin/train_dt" --data "$data" --out "$out/delta" --threads 2 --batch 64 --max-steps 100 \
          --val-max 1024 --warmup 50 --max-minutes 44 --patience 8 --seed 1
      else
        "$bin/train_dt" --data "$data" --out "$out/absolute" --action-mode absolute --threads 1 \
          --batch 64 --max-steps 50 --val-max 512 --warmup 50 --max-minutes 42 --patience 8 --seed 2
      fi
      ;;
    residual | residual_paper)
      data="$out/npcc_mix_phys.safetensors"
      # the expert mix of docs/dt.md#second-measurement, with the tuned AGC's own run of every
      # episode (--reference-rewards) for the relative return-to-go, half of the episodes on the
      # physical-inertia plant (docs/dataset.md#plant-variants)
      [[ -f $data ]] || "$bin/gen_dataset" --steps 200000 --seed 2026 \
        --behaviours mpc:6:0.25,lqr_ace:2:0.25,tuned_agc:2:0.25 --ou-kappa 0.01 --load-steps 2:4 \
        --ramps 0:2 --ramp-mw 50:300 --reference-rewards --physical-fraction 0.5 --threads 2 \
        --format safetensors --out "$data"
      # the same recipe; residual_paper only at the paper's size, on two threads
      size=(--layers 3 --heads 4 --d-model 128 --threads 1)
      [[ $v == residual ]] || size=(--layers 6 --heads 8 --d-model 256 --threads 2)
      "$bin/train_dt" --data "$data" --out "$out/$v" --action-space area_residual \
        --residual-mode level --state-features compact --rtg relative --action-scaling quantile \
        --loss huber --lr-schedule cosine --zero-init-head --prompt held-out --no-action-tanh \
        "${size[@]}" --context 32 --lr 1e-3 --lambda-ramp 0.1 --warmup 50 \
        --batch 64 --max-steps 250 --epochs 14 --val-max 1024 --patience 5 --seed 3 \
        --select-closed-loop 6 --lambda-churn 10
      ;;
    *)
      echo "train.sh: unknown variant '$v' (delta, absolute, residual, residual_paper)" >&2
      exit 2
      ;;
  esac
done
echo "trained into $out/{${variants[*]}}; copy model.safetensors, model_card.json, loss_curve.*, steps.csv to models/dt/<variant>/"
