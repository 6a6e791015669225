#!/bin/bash
# The recorded closed-loop campaign of docs/planning.md ("Closed loop on recorded traffic"): every
# ego on highD's five shared recordings, both agent modes and both episode sets, then the tables.
#
#   scripts/highd_closed_loop.sh [BUILD]           # BUILD: the build folder (default build)
#
# Environment:
#   MPDM_DATA_DIR  the shared data (default ../shared/data)
#   OUT            results (default out/highd-closed-loop); a finished run leaves NAME.jsonl.done
#                  and is skipped when the script runs again (stop and restart at will)
#   JOBS           shards per run (default 1). With JOBS > 1 the shards run under GNU parallel
#                  (Debian package `parallel`); PARALLEL_HOSTS (a --sshloginfile, ':' is this
#                  machine) spreads them over several hosts with the same checkout and data.
#   PER_RECORDING  episodes per recorded road of the 'all' set (default 20; 0 = all 9,687)
#   EGOS           the MPDM predictors to compare (default: vbin vlstm slstm clstm simp cv oracle)
#   LOG_EGOS       ... with log agents (default: vbin cv)
#   SETS           episode sets (default: cut-in all)
#
# highD is non-commercial research data: so are these results (../shared/data/highd/SOURCE.md).
set -euo pipefail

BUILD=${1:-build}
MPDM=$(realpath "$BUILD/bin/mpdm")
DATA=${MPDM_DATA_DIR:-../shared/data}
OUT=${OUT:-out/highd-closed-loop}
JOBS=${JOBS:-1}
PER_RECORDING=${PER_RECORDING:-20}
EGOS=${EGOS:-vbin vlstm slstm clstm simp cv oracle}
LOG_EGOS=${LOG_EGOS:-vbin cv}
SETS=${SETS:-cut-in all}
mkdir -p "$OUT"

RECORDINGS=()
for n in 01 06 26 30 36; do
  f="$DATA/highd/${n}_tracks.csv.gz"
  [ -f "$f" ] || { echo "highd_closed_loop.sh: $f not found (set MPDM_DATA_DIR)" >&2; exit 1; }
  RECORDINGS+=(--recording "$(realpath "$f")")
done

# run NAME SET AGENTS EGO: one campaign, sharded over JOBS workers, restartable.
run() {
  local name=$1 set=$2 agents=$3 ego=$4 file="$OUT/$1.jsonl"
  [ -f "$file.done" ] && return 0
  local args=("${RECORDINGS[@]}" --episode-set "$set" --agents "$agents" --ego "$ego")
  [ "$set" = all ] && args+=(--per-recording "$PER_RECORDING")
  echo "$(date +%T) load $(cut -d' ' -f1-3 /proc/loadavg): $name" >&2
  if [ "$JOBS" -gt 1 ]; then
    command -v parallel > /dev/null ||
      { echo "highd_closed_loop.sh: JOBS > 1 needs GNU parallel (apt-get install parallel)" >&2; exit 1; }
    local hosts=()
    [ -n "${PARALLEL_HOSTS:-}" ] && hosts=(--sshloginfile "$PARALLEL_HOSTS" --workdir "$PWD")
    parallel --halt now,fail=1 -j "$JOBS" "${hosts[@]}" \
      "$MPDM" closed-loop "${args[@]}" --shard {}/"$JOBS" --episodes-out "$file.{}" \
      '>' /dev/null ::: $(seq 1 "$JOBS")
    cat $(for k in $(seq 1 "$JOBS"); do echo "$file.$k"; done) > "$file"
  else
    "$MPDM" closed-loop "${args[@]}" --episodes-out "$file" > /dev/null
  fi
  touch "$file.done"
}

for set in $SETS; do
  for ego in $EGOS rule human; do run "$set-reactive-$ego" "$set" reactive "$ego"; done
  for ego in $LOG_EGOS rule human; do run "$set-log-$ego" "$set" log "$ego"; done
done

# The tables: all recordings, then one per recording (--scenario highd-NN takes both directions).
table() {
  local first=1
  for file in "$@"; do
    if [ $first = 1 ]; then
      "$MPDM" closed-loop --merge "$file" --markdown ${SCENARIO:+--scenario "$SCENARIO"}
      first=0
    else
      "$MPDM" closed-loop --merge "$file" --markdown ${SCENARIO:+--scenario "$SCENARIO"} | tail -1
    fi
  done
}
for set in $SETS; do
  for agents in reactive log; do
    files=()
    for ego in $EGOS rule human; do
      [ -f "$OUT/$set-$agents-$ego.jsonl.done" ] && files+=("$OUT/$set-$agents-$ego.jsonl")
    done
    echo
    echo "### $set episodes, $agents agents, all five recordings"
    echo
    table "${files[@]}"
    for n in 01 06 26 30 36; do
      echo
      echo "#### highd-$n"
      echo
      SCENARIO=highd-$n table "${files[@]}"
    done
  done
done
