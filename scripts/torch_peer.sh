#!/usr/bin/env bash
# This library against libtorch on the same VBIN / VLSTM weights (docs/speed.md), run twice: with
# the BLAS libtorch gets from Debian as it comes (OpenBLAS takes this machine's Zen 5 for a
# Haswell: AVX2 kernels), then with OpenBLAS's AVX-512 kernels (OPENBLAS_CORETYPE=SkylakeX), the
# best libtorch can do here. Prints both tables; JSON in out/bench/torch_peer_*.json.
#   scripts/torch_peer.sh [BUILD] [extra Google Benchmark flags]
set -euo pipefail
build=${1:-build}
shift || true
bin="$build/bench/torch_peer_benchmark"
if [ ! -x "$bin" ]; then
  echo "torch_peer.sh: $bin is not built: install libtorch-dev (apt-get install libtorch-dev" \
       "libopenblas0-openmp) and rebuild (make build)" >&2
  exit 2
fi
mkdir -p out/bench
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "== libtorch with Debian's BLAS as installed"
"$bin" --benchmark_out=out/bench/torch_peer_default.json --benchmark_out_format=json "$@"
echo "== libtorch with OpenBLAS's AVX-512 kernels (OPENBLAS_CORETYPE=SkylakeX)"
OPENBLAS_CORETYPE=SkylakeX "$bin" --benchmark_out=out/bench/torch_peer_avx512.json \
  --benchmark_out_format=json "$@"
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"
