//! Finding and loading `libonnxruntime`: a missing or broken library is an error that says
//! which files were looked for, and a project's `.venv` is found.
//!
//! One process loads one library, so everything runs in one test, failures first.
#![cfg(feature = "onnxruntime")]

mod project;
mod python;

use mecha10_vision::{load_backend, BackendKind, BackendOptions, Error, LoadRequest};
use project::{small_models, TestProject};

fn load(options: &BackendOptions) -> Result<(), Error> {
    let model = small_models().join("classifier.onnx");
    let request = LoadRequest {
        path: &model,
        shown: &model,
        input_size: [8, 8],
        hint: "",
        model_field: "model_path",
        input_size_field: "input_size",
    };
    load_backend(BackendKind::Onnxruntime, &request, options).map(|_| ())
}

#[test]
fn the_library_is_looked_for_reported_when_missing_and_found_in_the_venv() {
    if std::env::var_os("ORT_DYLIB_PATH").is_some() {
        eprintln!("ORT_DYLIB_PATH is set; the .venv lookup cannot be tested in this environment");
        return;
    }
    let project = TestProject::new();

    // No .venv at all.
    let error = load(&BackendOptions {
        project_root: project.root().to_path_buf(),
        ..BackendOptions::default()
    })
    .unwrap_err();
    let shown = error.to_string();
    assert!(
        shown.starts_with("onnxruntime backend unavailable: no libonnxruntime found: looked for ")
            && shown
                .contains(".venv/lib/python3*/site-packages/onnxruntime/capi/libonnxruntime.so*")
            && shown.contains("run `mecha10 setup`"),
        "{shown}"
    );
    assert_eq!(error.field(), Some("backend"));

    // A named library that is not there.
    let missing = project.root().join("nowhere/libonnxruntime.so");
    let error = load(&BackendOptions {
        onnxruntime_library: Some(missing.clone()),
        ..BackendOptions::default()
    })
    .unwrap_err();
    assert!(
        error
            .to_string()
            .contains(&format!("{}: not found", missing.display())),
        "{error}"
    );
    let Error::BackendUnavailable { looked_for, .. } = &error else {
        panic!("{error:?}");
    };
    assert_eq!(looked_for, &[missing]);

    // A file that is not a library, where pip would have put one.
    let fake = project.write(
        ".venv/lib/python3.99/site-packages/onnxruntime/capi/libonnxruntime.so.1.99.0",
        b"not an ELF file",
    );
    let error = load(&BackendOptions {
        project_root: project.root().to_path_buf(),
        ..BackendOptions::default()
    })
    .unwrap_err();
    assert!(
        error.to_string().contains(&format!("{}: ", fake.display()))
            && error.to_string().contains("cannot load libonnxruntime"),
        "{error}"
    );

    // The real one, found through the project's .venv.
    let venv = python::venv();
    let real = TestProject::new();
    std::os::unix::fs::symlink(venv.root(), real.root().join(".venv")).unwrap();
    load(&BackendOptions {
        project_root: real.root().to_path_buf(),
        ..BackendOptions::default()
    })
    .unwrap();
    let loaded = mecha10_vision::loaded_onnxruntime_library().unwrap();
    assert!(
        loaded.starts_with(real.root().join(".venv")),
        "{}",
        loaded.display()
    );
}
