#!/usr/bin/env bash
# Sets up a fresh machine for wheelleg: Debian packages, the MCU target, a
# virtual environment in .venv with the package and its test extras installed.
# Idempotent: re-running it reinstalls the package from the working tree.
set -euo pipefail
cd "$(dirname "$0")/.."

log() { printf '\n== setup: %s\n' "$*"; }

# Debian packages: OSMesa for headless MuJoCo rendering (video, pictures),
# qemu-system-arm for the processor-in-the-loop test, arm-none-eabi-size for the firmware size,
# Xvfb + xdotool + Mesa's GLX (llvmpipe) for the test of `wheelleg view` in a real X window;
# libclang-dev for bindgen (rust/sil-bindgen: the plant's MuJoCo bindings from MuJoCo's headers).
apt_pkgs=(libosmesa6 qemu-system-arm binutils-arm-none-eabi xvfb xdotool libgl1-mesa-dri libglx-mesa0 libclang-dev)
missing=()
for p in "${apt_pkgs[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if ((${#missing[@]})); then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    log "apt-get install ${missing[*]}"
    # Wait for a dpkg lock held by another apt run rather than failing at once.
    apt-get -o DPkg::Lock::Timeout=300 update -qq
    DEBIAN_FRONTEND=noninteractive apt-get -o DPkg::Lock::Timeout=300 install -y -qq --no-install-recommends \
      "${missing[@]}" >/dev/null
  else
    echo "setup: warning: missing Debian packages ${missing[*]} (not root); rendering and PIL tests will be skipped" >&2
  fi
fi

log "rust target thumbv7em-none-eabihf"
rustup target add thumbv7em-none-eabihf >/dev/null

PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  log "virtual environment .venv ($($PY --version))"
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
log "pip install .[test] (builds the Rust extension with maturin)"
.venv/bin/python -m pip install -q ".[test]"
.venv/bin/python -c "import wheelleg, sys; print('wheelleg', wheelleg.__version__, 'installed for', sys.version.split()[0])"
