#!/usr/bin/env bash
# The README's demo on the embedded default (no download): generates two minutes of calibrated
# US-101-like traffic, then reads it back as any NGSIM file is read (lanes estimated from the
# data, lane changes) and builds its behaviour dataset. When the real US-101 tracks are present
# (../shared/data or MPDM_DATA_DIR) they are summarised too. The planner demo replaces this once
# the planner lands (issues 7 and 9).
set -euo pipefail
build=${1:-build}
mpdm="$build/bin/mpdm"
mkdir -p out/demo
echo "== generating 2 minutes of us101-dense traffic (seed 1)"
"$mpdm" generate --scenario us101-dense --minutes 2 --seed 1 --out out/demo/us101-dense.csv
echo
echo "== reading it back"
"$mpdm" recording info out/demo/us101-dense.csv
echo
echo "== its behaviour dataset"
"$mpdm" dataset stats --cache "" out/demo/us101-dense.csv
data=${MPDM_DATA_DIR:-$(cd "$(dirname "$0")/.." && pwd)/../shared/data}
real="$data/ngsim/us101_0750am-0805am_subset370veh.csv"
if [ -f "$real" ]; then
  echo
  echo "== the real US-101 tracks ($real)"
  "$mpdm" recording info "$real"
fi
echo
echo "demo: outputs in out/demo/"
