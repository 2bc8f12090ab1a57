#!/usr/bin/env bash
# The Cortex-M4F figures of docs/firmware.md in one command: builds the
# release images, checks the FPU square root against libm (sqrt_check),
# prints the controller's flash and static RAM (controller − baseline) and
# the instruction counts per call under QEMU (tools/insn_stats.py: a whole
# 30 ms controller tick, one twin-sonar ping, the supervisor step and the
# identifier update; min, median, max over all calls of the run).
#
# usage: tools/figures.sh        (from examples/firmware; needs
#        qemu-system-arm and binutils-arm-none-eabi, as .ci/run installs)
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="$PWD/target"
cargo build --release --bins --quiet
elf=target/thumbv7em-none-eabihf/release
QEMU=(qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic
      -semihosting-config enable=on,target=native -kernel)
timeout 120 "${QEMU[@]}" "$elf/sqrt_check"
size_of() { arm-none-eabi-size -A "$1" | awk '
  $1 == ".vector_table" || $1 == ".text" || $1 == ".rodata" || $1 == ".data" { flash += $2 }
  $1 == ".data" || $1 == ".bss" || $1 == ".uninit" { ram += $2 }
  END { print flash, ram }'; }
read -r cf cr < <(size_of "$elf/controller")
read -r bf br < <(size_of "$elf/baseline")
echo
echo "| | flash | static RAM |"
echo "|---|---|---|"
echo "| controller | $cf B | $cr B |"
echo "| baseline | $bf B | $br B |"
echo "| **controller alone** | **$((cf - bf)) B** ($(awk "BEGIN { printf \"%.2f\", ($cf - $bf) / 1024 }") KiB; target ≤ 16 KiB) | **$((cr - br)) B** |"
echo
python3 tools/insn_stats.py "$elf/controller"
