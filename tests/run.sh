#!/usr/bin/env bash
# genu's whole test suite: installs the system packages the tests need (Debian 12, as root
# or with sudo), then runs every test of the workspace in one profile.
set -euo pipefail
cd "$(dirname "$0")/.."

# System packages: none are needed by the simulation core's tests. (The offscreen GUI
# snapshot tests, when they land, add Mesa's software renderer here.)
PACKAGES=()
if [ ${#PACKAGES[@]} -gt 0 ]; then
  missing=()
  for p in "${PACKAGES[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
  if [ ${#missing[@]} -gt 0 ]; then
    SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    $SUDO apt-get update -q
    $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
  fi
fi

cargo test --workspace --locked "$@"
