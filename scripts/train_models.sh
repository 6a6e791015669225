#!/usr/bin/env bash
# Trains the generated-traffic behaviour models (models/generated/*.safetensors) from scratch: generates calibrated
# traffic (six scenarios, 15 minutes each, training seeds 1-2) plus a held-out test set (seed 101),
# then trains VBIN, VLSTM and the paper's baselines SLSTM, CLSTM and SIMP with the same data and
# budget (EPOCHS, STRIDE, seed 1) and compares all five on the held-out set and the real US-101
# tracks (docs/results.md).
#   scripts/train_models.sh [BUILD_DIR]               (all five: about 2 hours on 2 cores)
#   MODELS="slstm clstm simp" scripts/train_models.sh  (a subset)
set -euo pipefail
build=${1:-build}
mpdm="$build/bin/mpdm"
out=out/train
mkdir -p "$out" models/generated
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
for model in ${MODELS:-vbin vlstm slstm clstm simp}; do
  "$mpdm" train --model "$model" "${train[@]}" --epochs "${EPOCHS:-8}" --stride "${STRIDE:-10}" \
    --seed 1 --out "models/generated/$model.safetensors" --curves "$out/$model.curves.csv"
done
held_out=()
for scenario in us101-free us101-dense us101-congested i80-free i80-dense i80-congested; do
  held_out+=(--data "$out/$scenario-seed101.csv")
done
bundled=()
for model in vbin vlstm slstm clstm simp; do
  [ -f "models/generated/$model.safetensors" ] && bundled+=("models/generated/$model.safetensors")
done
"$mpdm" eval --compare "${bundled[@]}" --split all "${held_out[@]}" \
  --out-md "$out/compare_generated.md" > "$out/compare_generated.txt"
real=()
for f in "${MPDM_DATA_DIR:-../shared/data}"/ngsim/us101_*_subset370veh.csv; do
  [ -f "$f" ] && real+=(--data "$f")
done
if [ ${#real[@]} -gt 0 ]; then
  "$mpdm" eval --compare "${bundled[@]}" --split all "${real[@]}" \
    --out-md "$out/compare_us101.md" > "$out/compare_us101.txt"
fi
