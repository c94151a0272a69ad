#!/usr/bin/env bash
# Installs deform's build dependencies from Debian 12 packages (idempotent:
# does nothing when they are already there). Needs root or sudo.
set -euo pipefail
packages=(build-essential cmake ninja-build libeigen3-dev libsuitesparse-dev libopenblas-dev
          catch2 libbenchmark-dev python3-matplotlib clang libfuzzer-14-dev libclang-rt-14-dev doxygen)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  echo "[deform] installing: ${missing[*]}" >&2
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
fi
