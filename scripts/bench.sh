#!/usr/bin/env bash
# Runs every Google Benchmark binary in BUILD/bench and keeps JSON results in out/bench/.
set -euo pipefail
build=${1:-build}
mkdir -p out/bench
for b in "$build"/bench/*; do
  [ -x "$b" ] || continue
  name=$(basename "$b")
  echo "== $name"
  "$b" --benchmark_out="out/bench/$name.json" --benchmark_out_format=json
done
