#!/usr/bin/env bash
# genu's whole test suite: installs the system packages the tests need (Debian 12, as root
# or with sudo), then runs every test of the workspace in one profile.
set -euo pipefail
cd "$(dirname "$0")/.."

# System packages: Mesa's software renderers (GL: llvmpipe, Vulkan: lavapipe) for the
# offscreen GUI snapshot tests, which run without a GPU or a display.
PACKAGES=(libegl1 libgl1-mesa-dri mesa-vulkan-drivers)
if [ ${#PACKAGES[@]} -gt 0 ]; then
  missing=()
  for p in "${PACKAGES[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
  if [ ${#missing[@]} -gt 0 ]; then
    SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    $SUDO apt-get update -q
    $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
  fi
fi

# a private runtime dir silences Vulkan's XDG_RUNTIME_DIR warning
if [ -z "${XDG_RUNTIME_DIR:-}" ] || [ ! -d "${XDG_RUNTIME_DIR}" ]; then
  export XDG_RUNTIME_DIR="$(mktemp -d)"
  chmod 700 "$XDG_RUNTIME_DIR"
fi

cargo test --workspace --locked "$@"
