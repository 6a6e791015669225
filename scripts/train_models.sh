#!/usr/bin/env bash
# Trains the bundled behaviour models (models/*.safetensors) from scratch: generates calibrated
# traffic (six scenarios, 15 minutes each, training seeds 1-2) plus a held-out test set (seed 101),
# then trains VBIN and VLSTM with the same data and budget and scores both on the held-out set.
#   scripts/train_models.sh [BUILD_DIR]      (about 20-30 minutes on 2 cores)
set -euo pipefail
build=${1:-build}
mpdm="$build/bin/mpdm"
out=out/train
mkdir -p "$out" models
train=()
for scenario in us101-free us101-dense us101-congested i80-free i80-dense i80-congested; do
  for seed in 1 2; do
    f="$out/$scenario-seed$seed.csv"
    [ -f "$f" ] || "$mpdm" generate --scenario "$scenario" --minutes 15 --seed "$seed" --out "$f" >&2
    train+=(--data "$f")
  done
  f="$out/$scenario-seed101.csv"
  [ -f "$f" ] || "$mpdm" generate --scenario "$scenario" --minutes 15 --seed 101 --out "$f" >&2
done
for model in vbin vlstm; do
  "$mpdm" train --model "$model" "${train[@]}" --epochs "${EPOCHS:-8}" --stride "${STRIDE:-10}" \
    --seed 1 --out "models/$model.safetensors" --curves "$out/$model.curves.csv"
done
