//! Helpers shared by integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// A file of `../shared/data`, or None (with the reason printed) when the data is absent.
pub fn shared_data(rel: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data")
        .join(rel);
    if p.exists() {
        Some(p)
    } else {
        println!(
            "skipping: {} is absent (the shared real-data folder is not beside the project)",
            p.display()
        );
        None
    }
}

pub fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}
