# Sourced by the training scripts: one training with the shared budget, restartable.
#   train_model MPDM MODEL OUT_FILE WORK_DIR DATA-ARGS...
# Skips a model whose file exists unless FORCE is set; keeps a checkpoint in WORK_DIR while it
# trains (a stopped run resumes from it) and logs to WORK_DIR/MODEL.log. Budget: EPOCHS=10,
# STRIDE=5, PATIENCE=3, SEED=1 unless set.
train_model() {
  local mpdm=$1 model=$2 file=$3 work=$4
  shift 4
  if [ -f "$file" ] && [ -z "${FORCE:-}" ]; then
    echo "$file exists (FORCE=1 retrains)" >&2
    return 0
  fi
  echo "== train $model ($(date -u +%H:%M:%S), load $(cut -d' ' -f1-3 /proc/loadavg))" >&2
  "$mpdm" train --model "$model" "$@" --epochs "${EPOCHS:-10}" --stride "${STRIDE:-5}" \
    --patience "${PATIENCE:-3}" --seed "${SEED:-1}" --checkpoint "$work/$model.ckpt" \
    --curves "$work/$model.curves.csv" --out "$file" 2> "$work/$model.log"
  tail -1 "$work/$model.log" >&2
  rm -f "$work/$model.ckpt" "$work/$model.ckpt".*
}
