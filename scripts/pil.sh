#!/usr/bin/env bash
# Processor-in-the-loop: wheelleg-core's Controller::step on an emulated
# Cortex-M4F (QEMU mps2-an386, thumbv7em-none-eabihf) over the recorded SIL
# runs rust/pil/frames/sil_modes_500hz.bin (every mode, jump phase, flight,
# faults, CAN loss), compared value by value with the host
# build of the same source (relative difference <= 1e-5, see
# rust/pil/src/compare.rs).
#
# Exit status: 0 pass (or qemu-system-arm absent: "SKIPPED: ..."), non-zero on
# a build failure, a QEMU failure or timeout, or any mismatch.
# PIL_TIMEOUT_S (default 120) bounds the QEMU run.
set -euo pipefail
cd "$(dirname "$0")/../rust/pil"

if ! command -v qemu-system-arm >/dev/null 2>&1; then
  echo "SKIPPED: qemu-system-arm not installed"
  exit 0
fi
host=$(rustc -vV | sed -n 's/^host: //p')
out=$(mktemp "${TMPDIR:-/tmp}/wheelleg-pil.XXXXXX")
trap 'rm -f "$out"' EXIT

# Build both sides back to back so they see the same source tree.
echo "== pil: build target (thumbv7em-none-eabihf) and host ($host)"
cargo build --release --quiet
cargo build --release --quiet --target "$host"
elf=target/thumbv7em-none-eabihf/release/wheelleg-pil

echo "== pil: no software f64 reachable from Controller::step in the M4F build"
if command -v arm-none-eabi-objdump >/dev/null 2>&1; then
  python3 ../../scripts/check_no_soft_f64.py "$elf"
else
  echo "FAIL: arm-none-eabi-objdump missing (scripts/setup.sh installs binutils-arm-none-eabi)" >&2
  exit 1
fi

echo "== pil: run on qemu-system-arm -M mps2-an386 -cpu cortex-m4 (-icount shift=0)"
start=$(date +%s.%N)
set +e
timeout "${PIL_TIMEOUT_S:-120}" qemu-system-arm -cpu cortex-m4 -machine mps2-an386 -nographic \
  -monitor none -serial none -semihosting-config enable=on,target=native -icount shift=0 \
  -kernel "$elf" >"$out"
rc=$?
set -e
end=$(date +%s.%N)
printf 'pil: qemu exit %d, wall time %.2f s, %d output lines\n' "$rc" "$(awk -v a="$start" -v b="$end" 'BEGIN { print b - a }')" "$(wc -l <"$out")"
if [ "$rc" -ne 0 ]; then
  echo "FAIL: qemu exited with $rc (124 = timeout)" >&2
  tail -5 "$out" >&2 || true
  exit 1
fi

echo "== pil: compare with the host"
"target/$host/release/wheelleg-pil" "$out"
