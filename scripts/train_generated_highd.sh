#!/usr/bin/env bash
# The sim-to-real yardstick of the traffic generator (docs/results.md, "The sim-to-real gap on
# highD"): trains VBIN and VLSTM on generated highD-like traffic ONLY and scores them on the real
# highD test sets, beside the models trained on real highD (models/*.safetensors).
#   scripts/train_generated_highd.sh [BUILD_DIR]     (about 5 minutes on 2 cores)
#   MODELS=vbin FORCE=1 scripts/train_generated_highd.sh
#   EXTRA_SEEDS="2 3" scripts/train_generated_highd.sh   (also training seeds 2 and 3, scored beside)
#   DATASETS="1,2 3,4 5,6" scripts/train_generated_highd.sh
#       (also trains on independently generated traffic: generator seeds 3-4 and 5-6, seed 1 of
#       each model, in out/gen-highd/data-3-4/ and data-5-6/; the F1 on real traffic depends as
#       much on which traffic was generated as on the training seed)
# Data: highd-{free,dense,congested}, 15 minutes each, generator seeds of the first DATASETS entry
# (default 1,2) for the shipped models, 101 held out; the population is
# traffic/data/population_highd.json (fitted to highD by `mpdm calibrate`), so the traffic and the
# models carry highD's terms: non-commercial research use only.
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
generate() {  # SCENARIO SEED: prints the file
  local f="$out/$1-seed$2_tracks.csv"  # a highD recording (traffic/highd_recording.h)
  [ -f "$f" ] || "$mpdm" generate --scenario "$1" --minutes 15 --seed "$2" --out "$f" \
    > "$out/$1-seed$2.log" 2>&1
  echo "$f"
}
scenarios=(highd-free highd-dense highd-congested)
read -r -a datasets <<< "${DATASETS:-1,2}"
held_out=()
for scenario in "${scenarios[@]}"; do held_out+=(--data "$(generate "$scenario" 101)"); done
extra_models=()
for d in "${!datasets[@]}"; do
  train=()
  for scenario in "${scenarios[@]}"; do
    for seed in ${datasets[$d]//,/ }; do train+=(--data "$(generate "$scenario" "$seed")"); done
  done
  if [ "$d" = 0 ]; then
    for model in ${MODELS:-vbin vlstm}; do
      train_model "$mpdm" "$model" "$models/$model.safetensors" "$out" "${train[@]}"
      # The spread over training seeds (the shipped model is seed 1): out/gen-highd/seedS/.
      for s in ${EXTRA_SEEDS:-}; do
        mkdir -p "$out/seed$s"
        SEED=$s train_model "$mpdm" "$model" "$out/seed$s/$model.safetensors" "$out/seed$s" \
          "${train[@]}"
      done
    done
  else
    work="$out/data-${datasets[$d]//,/-}"
    mkdir -p "$work"
    for model in ${MODELS:-vbin vlstm}; do
      train_model "$mpdm" "$model" "$work/$model.safetensors" "$work" "${train[@]}"
    done
    extra_models+=("$work")
  fi
done
compared=()
for model in vbin vlstm; do
  [ -f "models/$model.safetensors" ] && compared+=("models/$model.safetensors")
  [ -f "$models/$model.safetensors" ] && compared+=("$models/$model.safetensors")
  for s in ${EXTRA_SEEDS:-}; do
    [ -f "$out/seed$s/$model.safetensors" ] && compared+=("$out/seed$s/$model.safetensors")
  done
  for w in "${extra_models[@]}"; do
    [ -f "$w/$model.safetensors" ] && compared+=("$w/$model.safetensors")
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
