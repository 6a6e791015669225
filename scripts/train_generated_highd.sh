#!/usr/bin/env bash
# The sim-to-real yardstick of the traffic generator (docs/results.md, "The sim-to-real gap on
# highD"): trains VBIN and VLSTM on generated highD-like traffic ONLY and scores them on the real
# highD test sets, beside the models trained on real highD (models/*.safetensors).
#   scripts/train_generated_highd.sh [BUILD_DIR]     (about 5 minutes on 2 cores)
#   MODELS=vbin FORCE=1 scripts/train_generated_highd.sh
#   EXTRA_SEEDS="2 3" scripts/train_generated_highd.sh   (also training seeds 2 and 3, scored beside)
# Data: highd-{free,dense,congested}, 15 minutes each, seeds 1-2 for training, 101 held out; the
# population is traffic/data/population_highd.json (fitted to highD by `mpdm calibrate`), so the
# traffic and the models carry highD's terms: non-commercial research use only.
# Training: the budget of scripts/train_highd.sh (EPOCHS=10, STRIDE=5, PATIENCE=3, SEED=1).
# Scoring: (a) the vehicle-disjoint test split of highD 01, 26, 30, 36, (b) recording 06 whole,
# (c) the held-out generated traffic (recall there says how foreseeable generated lane changes
# are).
set -euo pipefail
source "$(dirname "$0")/train_common.sh"
build=${1:-build}
mpdm="$build/bin/mpdm"
data=${MPDM_DATA_DIR:-../shared/data}
out=out/gen-highd
models=models/generated/highd
mkdir -p "$out" "$models"
for id in 01 06 26 30 36; do
  f="$data/highd/${id}_tracks.csv.gz"
  [ -f "$f" ] || { echo "train_generated_highd: $f not found (set MPDM_DATA_DIR)" >&2; exit 1; }
done
train=() held_out=()
for scenario in highd-free highd-dense highd-congested; do
  for seed in 1 2 101; do
    f="$out/$scenario-seed$seed.csv"
    [ -f "$f" ] || "$mpdm" generate --scenario "$scenario" --minutes 15 --seed "$seed" --out "$f" \
      2> "$out/$scenario-seed$seed.log"
    if [ "$seed" = 101 ]; then held_out+=(--data "$f"); else train+=(--data "$f"); fi
  done
done
for model in ${MODELS:-vbin vlstm}; do
  train_model "$mpdm" "$model" "$models/$model.safetensors" "$out" "${train[@]}"
  # The spread over training seeds (the shipped model is seed 1): out/gen-highd/seedS/.
  for s in ${EXTRA_SEEDS:-}; do
    mkdir -p "$out/seed$s"
    SEED=$s train_model "$mpdm" "$model" "$out/seed$s/$model.safetensors" "$out/seed$s" "${train[@]}"
  done
done
compared=()
for model in vbin vlstm; do
  [ -f "models/$model.safetensors" ] && compared+=("models/$model.safetensors")
  [ -f "$models/$model.safetensors" ] && compared+=("$models/$model.safetensors")
  for s in ${EXTRA_SEEDS:-}; do
    [ -f "$out/seed$s/$model.safetensors" ] && compared+=("$out/seed$s/$model.safetensors")
  done
done
fit=()
for id in 01 26 30 36; do fit+=(--data "$data/highd/${id}_tracks.csv.gz"); done
compare() {  # NAME EVAL-ARGS...
  local name=$1; shift
  echo "== eval $name ($(date -u +%H:%M:%S), load $(cut -d' ' -f1-3 /proc/loadavg))" >&2
  "$mpdm" eval --compare "${compared[@]}" "$@" --out-md "$out/$name.md" --json > "$out/$name.json"
}
compare highd_test "${fit[@]}"
compare highd_rec06 --split all --data "$data/highd/06_tracks.csv.gz"
compare generated_held_out --split all "${held_out[@]}"
echo "train_generated_highd: tables in $out/*.md" >&2
