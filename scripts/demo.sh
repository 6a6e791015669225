#!/usr/bin/env bash
# The README's demo (`make demo`, after the build): the MPDM planner with VBIN driving 60 s in
# calibrated US-101-like traffic, drawn as an animated GIF, PNG frames and a timeline (out/demo/).
# When the real US-101 tracks are present (MPDM_DATA_DIR, else ../shared/data) a 20 s replay of
# them follows, with every vehicle's predicted behaviour against what it did and an MPDM ego
# taking over one of them (out/demo-recorded/), and likewise on a highD recording when the shared
# highD data is there (out/demo-highd/). docs/demos.md explains the pictures.
set -euo pipefail
build=${1:-build}
mpdm="$build/bin/mpdm"
# Seed 17: an episode in which the ego brakes behind slow traffic, changes lanes and speeds up (in
# most seeds of us101-dense it keeps its lane throughout).
echo "== mpdm demo run: MPDM + VBIN, 60 s in us101-dense traffic (seed 17)"
"$mpdm" demo run --scenario us101-dense --seconds 60 --seed 17 --ego vbin --out out/demo
data=${MPDM_DATA_DIR:-$(cd "$(dirname "$0")/.." && pwd)/../shared/data}
real=$(ls "$data"/ngsim/us101_* 2>/dev/null | head -n 1 || true)
if [ -n "$real" ]; then
  echo
  echo "== mpdm demo recorded: 20 s of the real US-101 tracks ($real)"
  "$mpdm" demo recorded --recording "$real" --seconds 20 --out out/demo-recorded
else
  echo
  echo "(no real NGSIM tracks in $data/ngsim: skipping mpdm demo recorded)"
fi
highd="$data/highd/01_tracks.csv.gz"
[ -f "$highd" ] || highd=""
if [ -n "$highd" ]; then
  echo
  echo "== mpdm demo recorded: 20 s of real highD traffic ($highd; non-commercial research data)"
  "$mpdm" demo recorded --recording "$highd" --seconds 20 --out out/demo-highd
fi
echo
echo "demo: pictures in out/demo/ (demo.gif, frames/, timeline.png)${real:+ and out/demo-recorded/}${highd:+ and out/demo-highd/}"
