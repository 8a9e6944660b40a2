//! The committed bindings are what the installed MuJoCo headers give.
#![allow(clippy::panic)]

use std::path::PathBuf;

#[test]
fn committed_bindings_match_the_installed_headers() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let python = std::env::var_os("WHEELLEG_PYTHON").map_or_else(|| root.join(".venv/bin/python"), PathBuf::from);
    let include = wheelleg_sil_bindgen::include_dir(&python).unwrap_or_else(|e| panic!("{e}"));
    let fresh = wheelleg_sil_bindgen::generate(&include).unwrap_or_else(|e| panic!("{e}"));
    let path = root.join("rust/sil/src/mujoco_sys.rs");
    let committed = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        fresh == committed,
        "{} is not what the installed MuJoCo headers give: run `bash scripts/gen_mujoco_bindings.sh`",
        path.display()
    );
}
