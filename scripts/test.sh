#!/usr/bin/env bash
# Every test of wheelleg, in the order that fails fastest. Expects
# scripts/setup.sh to have run. Exits non-zero on the first failing step.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python
[ -x "$PY" ] || { echo "test: .venv missing — run scripts/setup.sh first" >&2; exit 2; }

step() { printf '\n== test: %s\n' "$*"; }

step "cargo fmt --check"
cargo fmt --all --check

step "cargo clippy (workspace, all targets, -D warnings)"
cargo clippy --workspace --all-targets --quiet -- -D warnings

step "cargo test (workspace)"
cargo test --workspace

step "core builds for the MCU (thumbv7em-none-eabihf, release)"
cargo build -p wheelleg-core --target thumbv7em-none-eabihf --release --quiet

step "example firmware for the STM32F407: fmt, clippy and release build (rust/firmware)"
(cd rust/firmware && cargo fmt --check && cargo clippy --release --quiet -- -D warnings && cargo build --release --quiet)
fw=rust/firmware/target/thumbv7em-none-eabihf/release/wheelleg-firmware
if command -v arm-none-eabi-size >/dev/null; then
  arm-none-eabi-size "$fw" || true
  python3 scripts/check_no_soft_f64.py "$fw" --all
fi
step "example firmware at 1 kHz builds (feature control-1khz; CAN loads checked at compile time)"
(cd rust/firmware && cargo build --release --quiet --features control-1khz)

step "processor-in-the-loop: Controller::step on an emulated Cortex-M4F vs the host"
if [ -n "${CI:-}" ] && ! command -v qemu-system-arm >/dev/null; then
  echo "test: qemu-system-arm is missing in CI (scripts/setup.sh installs it)" >&2
  exit 1
fi
bash scripts/pil.sh

if [ -n "${CI:-}" ]; then
  for tool in Xvfb xdotool; do
    command -v "$tool" >/dev/null || { echo "test: $tool is missing in CI (scripts/setup.sh installs it)" >&2; exit 1; }
  done
fi

step "ruff check (python, lqr_design, tests, benchmarks, scripts, rust/pil, examples)"
"$PY" -m ruff check python lqr_design tests benchmarks scripts rust/pil examples

step "ruff format --check"
"$PY" -m ruff format --check python lqr_design tests benchmarks scripts rust/pil examples

step "mypy (python/wheelleg, lqr_design; pyproject.toml [tool.mypy])"
"$PY" -m mypy

step "type stubs match the extension (mypy.stubtest)"
"$PY" -m mypy.stubtest wheelleg._native

if [ -f lqr_design/__main__.py ]; then
  step "committed gains are the ones the model gives (python -m lqr_design --check)"
  "$PY" -m lqr_design --check
fi

step "pytest"
set +e
"$PY" -m pytest "$@"
rc=$?
set -e
case $rc in
  0) ;;
  5) echo "test: pytest collected no tests — that is a failure here" >&2; exit 1 ;;
  *) echo "test: pytest failed with exit code $rc" >&2; exit "$rc" ;;
esac
echo
echo "== test: all steps passed"
