#!/usr/bin/env bash
# Install the AVR toolchain used by `make firmware`, `make simavr-harness` and tests/firmware/:
# gcc-avr, avr-libc, the Arduino AVR core, simavr (+ libsimavr-dev for the harness), avrdude.
# Debian/Ubuntu only (apt-get). Idempotent: exits quickly when everything is already there.
set -euo pipefail

PKGS=(gcc-avr binutils-avr avr-libc arduino-core-avr simavr libsimavr-dev avrdude
      libelf-dev pkg-config gcc g++ make)

missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install_avr_toolchain: all packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install_avr_toolchain: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
