#!/usr/bin/env bash
# Installs the Debian 12 packages morphtable needs to build, run and test; does nothing when all are there.
set -euo pipefail

packages=(
  build-essential meson ninja-build pkg-config
  libvulkan-dev mesa-vulkan-drivers vulkan-tools vulkan-validationlayers glslang-tools
  libglfw3-dev libtinygltf-dev libstb-dev fonts-dejavu-core
  libsuitesparse-dev libopenblas0-pthread
  libinput-dev libudev-dev
  libcmocka-dev
  clang libclang-rt-14-dev
  xvfb xauth python3
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

echo "setup: installing ${missing[*]}" >&2
sudo=""
if [ "$(id -u)" -ne 0 ]; then
  sudo="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "setup: done" >&2
