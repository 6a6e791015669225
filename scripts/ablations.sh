#!/usr/bin/env bash
# The ablation rows of docs/results.md: VBIN and VLSTM retrained with one design choice changed
# at a time (same data, budget and seed as scripts/train_models.sh), a second seed of each as the
# yardstick for run-to-run noise, then every variant next to the bundled model on the held-out
# generated traffic and on the real US-101 tracks, with and without the fitted temperature.
#   scripts/ablations.sh [BUILD_DIR]   (about an hour on 2 cores; needs out/train from
#                                       scripts/train_models.sh, which generates it first)
# Variants already in out/ablation are not retrained.
set -euo pipefail
build=${1:-build}
mpdm="$build/bin/mpdm"
out=out/ablation
mkdir -p "$out"
scenarios="us101-free us101-dense us101-congested i80-free i80-dense i80-congested"
train=()
held_out=()
for scenario in $scenarios; do
  for seed in 1 2; do train+=(--data "out/train/$scenario-seed$seed.csv"); done
  held_out+=(--data "out/train/$scenario-seed101.csv")
done
for f in "${train[@]}" "${held_out[@]}"; do
  [ "$f" = --data ] || [ -f "$f" ] || { echo "missing $f: run scripts/train_models.sh first" >&2; exit 1; }
done

variant() {  # NAME MODEL SEED FLAGS...
  local name=$1 model=$2 seed=$3
  shift 3
  [ -f "$out/$name.safetensors" ] && return 0
  echo "== training $name: --model $model $*" >&2
  "$mpdm" train --model "$model" "${train[@]}" --epochs "${EPOCHS:-8}" --stride "${STRIDE:-10}" \
    --seed "$seed" "$@" --out "$out/$name.safetensors" 2> "$out/$name.log"
  tail -n 1 "$out/$name.log" >&2
}
variant vbin-seed2 vbin 2
variant vbin-class-weights vbin 1 --class-weights
variant vbin-no-normalization vbin 1 --no-normalization
variant vbin-virtual-mean vbin 1 --virtual-neighbors mean
variant vbin-no-niu-relu vbin 1 --no-niu-relu
variant vlstm-seed2 vlstm 2
variant vlstm-class-weights vlstm 1 --class-weights
variant vlstm-no-normalization vlstm 1 --no-normalization

models=(models/generated/vbin.safetensors "$out"/vbin-*.safetensors models/generated/vlstm.safetensors
        "$out"/vlstm-*.safetensors)
real=()
for f in "${MPDM_DATA_DIR:-../shared/data}"/ngsim/us101_*_subset370veh.csv; do
  [ -f "$f" ] && real+=(--data "$f")
done
compare() {  # NAME DATA_ARGS... -- MODEL... [--no-temperature]
  local name=$1
  shift
  echo "== scoring $name" >&2
  "$mpdm" eval --compare --split all "$@" --out-md "$out/$name.md" --json > "$out/$name.json"
}
compare generated "${held_out[@]}" "${models[@]}"
# The fitted temperature as an ablation of its own: the bundled models' raw softmax.
compare generated-raw "${held_out[@]}" models/generated/vbin.safetensors models/generated/vlstm.safetensors \
  --no-temperature
if [ ${#real[@]} -gt 0 ]; then
  compare us101 "${real[@]}" "${models[@]}"
  compare us101-raw "${real[@]}" models/generated/vbin.safetensors models/generated/vlstm.safetensors --no-temperature
fi
echo "wrote $out/{generated,generated-raw,us101,us101-raw}.{md,json}" >&2
