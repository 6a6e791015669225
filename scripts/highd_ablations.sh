#!/usr/bin/env bash
# The real-data rows of docs/results.md ("Real traffic: highD"): VBIN retrained on highD with one
# design choice changed at a time (the budget of scripts/train_highd.sh), a second seed of VBIN
# and of VLSTM as the yardstick for run-to-run noise, generated pretraining + highD fine-tuning,
# and each model's training throughput on one thread; then every variant next to the bundled
# models on the highD test split and on recording 06 (held out whole).
#   scripts/highd_ablations.sh [BUILD_DIR]   (about 30 minutes on 2 cores; needs the models of
#                                             scripts/train_highd.sh)
# Variants already in out/highd-ablation are not retrained.
set -euo pipefail
build=${1:-build}
mpdm="$build/bin/mpdm"
data=${MPDM_DATA_DIR:-../shared/data}
out=out/highd-ablation
mkdir -p "$out"
fit=()
for id in 01 26 30 36; do fit+=(--data "$data/highd/${id}_tracks.csv.gz"); done
budget=(--epochs "${EPOCHS:-10}" --stride "${STRIDE:-5}" --patience "${PATIENCE:-3}")

variant() {  # NAME MODEL SEED FLAGS...
  local name=$1 model=$2 seed=$3
  shift 3
  [ -f "$out/$name.safetensors" ] && return 0
  echo "== training $name: --model $model --seed $seed $* (load $(cut -d' ' -f1 /proc/loadavg))" >&2
  "$mpdm" train --model "$model" "${fit[@]}" "${budget[@]}" --seed "$seed" "$@" \
    --out "$out/$name.safetensors" 2> "$out/$name.log"
  tail -n 1 "$out/$name.log" >&2
}
variant vbin-seed2 vbin 2
variant vlstm-seed2 vlstm 2
variant vbin-virtual-mean vbin 1 --virtual-neighbors mean
variant vbin-no-normalization vbin 1 --no-normalization
variant vbin-no-niu-relu vbin 1 --no-niu-relu
# A regulariser against memorising the training split's few hundred lane changes (AdamW).
variant vbin-weight-decay vbin 1 --weight-decay 0.1
# Generated pretraining, then highD at a tenth of the learning rate (the pretrained features are
# kept; a fresh start's rate would undo them within an epoch).
variant vbin-finetuned vbin 1 --init models/generated/vbin.safetensors --lr 0.0001
variant vlstm-finetuned vlstm 1 --init models/generated/vlstm.safetensors --lr 0.0001

# Training throughput on one thread (the trainings above use two): one epoch each.
for kind in vbin vlstm slstm clstm simp; do
  [ -f "$out/throughput-$kind-1thread.safetensors.curves.csv" ] && continue
  "$mpdm" train --model "$kind" "${fit[@]}" --epochs 1 --stride "${STRIDE:-5}" --threads 1 \
    --out "$out/throughput-$kind-1thread.safetensors" 2> /dev/null
done

compare() {  # NAME EVAL-ARGS... MODEL...
  local name=$1
  shift
  echo "== scoring $name" >&2
  "$mpdm" eval --compare "$@" --out-md "$out/$name.md" --json > "$out/$name.json"
}
models=(models/vbin.safetensors "$out"/vbin-*.safetensors models/vlstm.safetensors
        "$out"/vlstm-*.safetensors)
compare test "${fit[@]}" "${models[@]}"
compare rec06 --split all --data "$data/highd/06_tracks.csv.gz" "${models[@]}"
compare test-raw "${fit[@]}" models/vbin.safetensors models/vlstm.safetensors --no-temperature
echo "wrote $out/{test,rec06,test-raw}.{md,json}; one-thread throughput in $out/throughput-*.curves.csv" >&2
