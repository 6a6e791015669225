#!/usr/bin/env bash
# The README's demo. Until the planner lands (issues 7 and 9), it summarises the real US-101
# tracks: rows, vehicles, frames, the lane geometry estimated from the data and the lane changes.
set -euo pipefail
build=${1:-build}
data=${MPDM_DATA_DIR:-$(cd "$(dirname "$0")/.." && pwd)/../shared/data}
file="$data/ngsim/us101_0750am-0805am_subset370veh.csv"
if [ ! -f "$file" ]; then
  echo "demo: $file not found; set MPDM_DATA_DIR to the folder holding ngsim/" >&2
  exit 1
fi
mkdir -p out/demo
"$build/bin/mpdm" recording info "$file"
"$build/bin/mpdm" recording info --json "$file" > out/demo/recording_info.json
echo "demo: wrote out/demo/recording_info.json"
