//! `wheelleg-sil-bindgen PYTHON OUT`: writes the bindings for the mujoco package of PYTHON to OUT.

use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    let (Some(python), Some(out)) = (args.get(1), args.get(2)) else {
        eprintln!("usage: wheelleg-sil-bindgen PYTHON OUT.rs");
        return ExitCode::FAILURE;
    };
    let text =
        wheelleg_sil_bindgen::include_dir(&PathBuf::from(python)).and_then(|inc| wheelleg_sil_bindgen::generate(&inc));
    match text.and_then(|t| std::fs::write(out, t).map_err(|e| format!("{out}: {e}"))) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("wheelleg-sil-bindgen: {e}");
            ExitCode::FAILURE
        }
    }
}
