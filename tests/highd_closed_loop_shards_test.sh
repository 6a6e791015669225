#!/bin/bash
# scripts/highd_closed_loop.sh's GNU parallel path: the campaign run as two shards under GNU
# parallel and merged gives the same tables as one run (planning times aside). Exit 77 (skipped)
# without highD data or without GNU parallel.
set -euo pipefail
BUILD=$(realpath "$1")
SRC=$(realpath "$2")
DATA=${MPDM_DATA_DIR:-$SRC/../shared/data}
[ -f "$DATA/highd/01_tracks.csv.gz" ] || { echo "skipped: no highD data under $DATA"; exit 77; }
command -v parallel > /dev/null || { echo "skipped: GNU parallel not installed"; exit 77; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cd "$SRC"
for jobs in 1 2; do
  SETS=all PER_RECORDING=1 EGOS=cv LOG_EGOS=cv JOBS=$jobs OUT="$tmp/jobs$jobs" MPDM_DATA_DIR="$DATA" \
    scripts/highd_closed_loop.sh "$BUILD" > "$tmp/jobs$jobs.md" 2> "$tmp/jobs$jobs.log"
done
[ -f "$tmp/jobs2/all-reactive-cv.jsonl.2" ] || { echo "the second shard did not run"; exit 1; }
grep -q '^| mpdm+cv | 10 |' "$tmp/jobs1.md" || { echo "no table row for 10 episodes"; exit 1; }
# Field 16 is the planning time, the one column that may differ.
diff <(cut -d'|' -f1-15 "$tmp/jobs1.md") <(cut -d'|' -f1-15 "$tmp/jobs2.md")
echo "one run and two shards agree"
