#!/usr/bin/env bash
# Regenerates rust/sil/src/mujoco_sys.rs (the plant's MuJoCo bindings) from the headers of
# the `mujoco` package installed in .venv (or $WHEELLEG_PYTHON). Needs libclang (libclang-dev).
set -euo pipefail
cd "$(dirname "$0")/.."
python=${WHEELLEG_PYTHON:-$PWD/.venv/bin/python}
cargo run -q --release -p wheelleg-sil-bindgen -- "$python" rust/sil/src/mujoco_sys.rs
echo "wrote rust/sil/src/mujoco_sys.rs for mujoco $("$python" -c 'import mujoco; print(mujoco.__version__)')"
