#!/usr/bin/env bash
# Retraining for the SPEC 7.5 data-fraction and control-step ablations (written by
# paper/ablations; run from the repository root). Each checkpoint trains for at most $M minutes
# (GRIDSHIELD_RETRAIN_MINUTES, default 44 as the shipped model): about 4.5 h on 2 cores in all.
# A checkpoint already trained is kept; delete its folder to retrain it.
set -euo pipefail
B=${GRIDSHIELD_BUILD_DIR:-build}
D=${GRIDSHIELD_RETRAIN_DATASET:-results/ablations/retrain/npcc_12h_k0.005.h5}
M=${GRIDSHIELD_RETRAIN_MINUTES:-44}
mkdir -p "$(dirname "$D")"
[ -f "$D" ] || $B/bin/gen_dataset --hours 12 --seed 42 --ou-kappa 0.005 --out "$D"
[ -f results/ablations/retrain/fraction_10/model.safetensors ] || $B/bin/train_dt --data "$D" --out results/ablations/retrain/fraction_10 --fraction 0.10 --threads 2 --batch 64 --max-steps 100 --val-max 1024 --warmup 50 --max-minutes "$M" --patience 5 --seed 1
[ -f results/ablations/retrain/fraction_25/model.safetensors ] || $B/bin/train_dt --data "$D" --out results/ablations/retrain/fraction_25 --fraction 0.25 --threads 2 --batch 64 --max-steps 100 --val-max 1024 --warmup 50 --max-minutes "$M" --patience 5 --seed 1
[ -f results/ablations/retrain/fraction_50/model.safetensors ] || $B/bin/train_dt --data "$D" --out results/ablations/retrain/fraction_50 --fraction 0.50 --threads 2 --batch 64 --max-steps 100 --val-max 1024 --warmup 50 --max-minutes "$M" --patience 5 --seed 1
[ -f results/ablations/retrain/fraction_75/model.safetensors ] || $B/bin/train_dt --data "$D" --out results/ablations/retrain/fraction_75 --fraction 0.75 --threads 2 --batch 64 --max-steps 100 --val-max 1024 --warmup 50 --max-minutes "$M" --patience 5 --seed 1
[ -f results/ablations/retrain/fraction_100/model.safetensors ] || $B/bin/train_dt --data "$D" --out results/ablations/retrain/fraction_100 --fraction 1.00 --threads 2 --batch 64 --max-steps 100 --val-max 1024 --warmup 50 --max-minutes "$M" --patience 5 --seed 1
# The paper's Δt sweep used one independently retrained checkpoint (batch 256, early stopping):
[ -f results/ablations/retrain/dt_sweep/model.safetensors ] || $B/bin/train_dt --data "$D" --out results/ablations/retrain/dt_sweep --threads 2 --batch 256 --max-steps 25 --val-max 1024 --warmup 12 --max-minutes "$M" --patience 5 --seed 3
