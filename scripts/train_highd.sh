#!/usr/bin/env bash
# Trains the bundled behaviour models (models/*.safetensors) on real highD traffic and scores them
# (docs/results.md, "Real traffic: highD"). highD is licensed for non-commercial research only,
# and so is every model this script writes.
#   scripts/train_highd.sh [BUILD_DIR]              all five (about 30 minutes on 2 cores)
#   MODELS="vbin simp" scripts/train_highd.sh       a subset
#   FORCE=1 scripts/train_highd.sh                  retrain models that exist already
# Training: recordings 01, 26, 30, 36 (training split; early stopping on their validation split),
# the same budget for every model (EPOCHS=10, STRIDE=5, PATIENCE=3, batch 128, Adam 1e-3, SEED=1).
# Restartable: each training keeps a checkpoint in out/highd/ and resumes from it.
# Scoring: the vehicle-disjoint test split of 01, 26, 30, 36; recording 06 (location C) held out
# whole; the real US-101 subsets; and the generated-traffic models (models/generated/) on the first
# two, the sim-to-real gap.
set -euo pipefail
source "$(dirname "$0")/train_common.sh"
build=${1:-build}
mpdm="$build/bin/mpdm"
data=${MPDM_DATA_DIR:-../shared/data}
out=out/highd
mkdir -p "$out"
fit=()
for id in 01 26 30 36; do fit+=(--data "$data/highd/${id}_tracks.csv.gz"); done
for f in "${fit[@]}" "$data/highd/06_tracks.csv.gz"; do
  [ "$f" = --data ] || [ -f "$f" ] || { echo "train_highd: $f not found (set MPDM_DATA_DIR)" >&2; exit 1; }
done
kinds=(vbin vlstm slstm clstm simp)
for model in ${MODELS:-${kinds[*]}}; do
  train_model "$mpdm" "$model" "models/$model.safetensors" "$out" "${fit[@]}"
done
bundled=() generated=()
for model in "${kinds[@]}"; do
  [ -f "models/$model.safetensors" ] && bundled+=("models/$model.safetensors")
  [ -f "models/generated/$model.safetensors" ] && generated+=("models/generated/$model.safetensors")
done
compare() {  # NAME MODELS... -- EVAL-ARGS...
  local name=$1; shift
  local models=()
  while [ "$1" != -- ]; do models+=("$1"); shift; done
  shift
  echo "== eval $name" >&2
  "$mpdm" eval --compare "${models[@]}" "$@" --out-md "$out/$name.md" --plots-out "$out/plots-$name" \
    --json > "$out/$name.json"
}
compare test "${bundled[@]}" -- "${fit[@]}"
compare rec06 "${bundled[@]}" -- --split all --data "$data/highd/06_tracks.csv.gz"
us101=()
for f in "$data"/ngsim/us101_*_subset370veh.csv; do [ -f "$f" ] && us101+=(--data "$f"); done
[ ${#us101[@]} -gt 0 ] && compare us101 "${bundled[@]}" -- --split all "${us101[@]}"
compare generated_on_test "${generated[@]}" -- "${fit[@]}"
compare generated_on_rec06 "${generated[@]}" -- --split all --data "$data/highd/06_tracks.csv.gz"
echo "train_highd: tables in $out/*.md" >&2
