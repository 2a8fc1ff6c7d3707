#!/usr/bin/env bash
# genu's whole test suite: installs the system packages the build and the tests need (Debian
# 12, as root or with sudo), checks the formatting and the lints, then runs every test of the
# workspace in the release profile — the profile `cargo run --release` builds, so the two
# README commands share one build of the dependencies.
set -euo pipefail
cd "$(dirname "$0")/.."

# System packages: a C toolchain for the dependencies' build scripts (gcc, libc6-dev),
# Mesa's software renderers (GL: llvmpipe, Vulkan: lavapipe) for the offscreen GUI snapshot
# tests, which run without a GPU or a display, and Chromium for the test that opens the HTML
# report headless.
PACKAGES=(gcc libc6-dev libegl1 libgl1-mesa-dri mesa-vulkan-drivers chromium)
missing=()
for p in "${PACKAGES[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  echo "tests/run.sh: installing ${missing[*]}" >&2
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# rustfmt and clippy come with rustup's default profile; a minimal profile lacks them
for component in rustfmt clippy; do
  tool=$([ "$component" = rustfmt ] && echo fmt || echo clippy)
  if ! cargo "$tool" --version >/dev/null 2>&1; then
    rustup component add "$component" || {
      echo "tests/run.sh: cargo $tool is missing and 'rustup component add $component' failed" >&2
      exit 1
    }
  fi
done

# a private runtime dir silences Vulkan's XDG_RUNTIME_DIR warning
if [ -z "${XDG_RUNTIME_DIR:-}" ] || [ ! -d "${XDG_RUNTIME_DIR}" ]; then
  export XDG_RUNTIME_DIR="$(mktemp -d)"
  chmod 700 "$XDG_RUNTIME_DIR"
fi

echo "tests/run.sh: cargo fmt --check" >&2
cargo fmt --all --check
echo "tests/run.sh: cargo clippy -D warnings" >&2
cargo clippy --workspace --all-targets --locked -- -D warnings
echo "tests/run.sh: cargo test --release" >&2
cargo test --workspace --release --locked "$@"
