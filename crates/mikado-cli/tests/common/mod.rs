//! What the binary's integration tests share: a fresh directory per test, running the built
//! `mikado` in it, and reading its files back.
#![allow(dead_code)] // each test file uses its own subset

use std::path::Path;
use std::process::{Command, Output};

/// A fresh, empty directory for one test (`suite` keeps the test files apart), removed when
/// the test passes.
pub fn temp_dir(suite: &str, tag: &str) -> mikado_testkit::TempDir {
    mikado_testkit::TempDir::new(&format!("mikado-cli-{suite}"), tag)
}

/// Runs the `mikado` binary with `args` in `dir`.
pub fn mikado(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mikado"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("the mikado binary runs")
}

/// A file's bytes; panics naming the file.
pub fn read(path: impl AsRef<Path>) -> Vec<u8> {
    std::fs::read(path.as_ref()).unwrap_or_else(|e| panic!("{}: {e}", path.as_ref().display()))
}
