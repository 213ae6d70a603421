#!/usr/bin/env bash
# Installs what a fresh Debian 12/13 machine needs to build and test glints.
# Idempotent and quick when everything is present. Run as root (or with sudo available).
# slurm-wlm and munge are for the tests of `glints farm slurm` (tests/farm_slurm.rs), which
# start a one-node cluster of their own; nothing here starts or configures a Slurm service.
set -euo pipefail
pkgs=(libembree-dev libopenimageio-dev libclang-dev clang pkg-config make g++ cmake fonts-dejavu-core
  slurm-wlm munge python3-venv libllvm19)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}" >&2
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO=sudo
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
if ! command -v cargo >/dev/null 2>&1; then
  [ -x "$HOME/.cargo/bin/cargo" ] || { echo "setup: no Rust toolchain (cargo) found; install rustup" >&2; exit 1; }
fi
