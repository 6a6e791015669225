#!/usr/bin/env bash
# Installs the Debian packages the project builds with. Idempotent: when everything is present it
# only checks (well under a second) and installs nothing.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config
  clang libclang-rt-14-dev          # libFuzzer target and sanitizer runtime
  libeigen3-dev                     # Eigen 3.4: geometry and the network core
  libompl-dev                       # OMPL 1.5: lane-change reference paths
  libceres-dev                      # Ceres 2.1: traffic calibration
  cyclonedds-dev cyclonedds-tools   # Cyclone DDS 0.10 and idlc
  libgtest-dev libgmock-dev libbenchmark-dev
  nlohmann-json3-dev                # JSON output and safetensors headers
  libcairo2-dev                     # pictures (PNG)
  libgif-dev                        # animations (GIF)
  zlib1g-dev                        # gzip-compressed recordings (highD)
  parallel                          # GNU parallel: sharded closed-loop campaigns
  openssl                           # DDS Security: the demo PKI (scripts/dds_security.sh)
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

echo "setup: installing ${missing[*]}" >&2
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "setup: done" >&2
