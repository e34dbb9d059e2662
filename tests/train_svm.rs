//! `sonarflow train svm`: grid search on CSV samples, a JSON model, held-out accuracy.

mod common;

use sonarflow_operators::classify::svm::Model;
use std::fmt::Write as _;
use std::process::Command;

fn rings(n: usize, seed: u64) -> String {
    let mut s = String::from("label,x,y\n");
    let mut state = seed;
    let mut uniform = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for k in 0..n {
        let label = k % 2;
        let r = if label == 0 { 1.0 } else { 3.0 } + 0.6 * (uniform() - 0.5);
        let t = std::f64::consts::TAU * uniform();
        let _ = writeln!(s, "{label},{},{}", r * t.cos(), r * t.sin());
    }
    s
}

#[test]
fn train_svm_selects_a_model_that_generalises() {
    let dir = common::Scratch::new("train");
    std::fs::create_dir_all(&dir).unwrap();
    let (train, test, model) = (
        dir.join("train.csv"),
        dir.join("test.csv"),
        dir.join("m.json"),
    );
    std::fs::write(&train, rings(120, 1)).unwrap();
    std::fs::write(&test, rings(200, 2)).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .args(["train", "svm"])
        .arg(&train)
        .arg("--out")
        .arg(&model)
        .arg("--test")
        .arg(&test)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("best of 110 settings"), "{stdout}");
    let acc: f64 = stdout
        .split("held-out accuracy ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{stdout}"));
    assert!(acc > 0.95, "{stdout}");
    let m: Model = serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    assert_eq!(m.labels, [0, 1]);
    assert_eq!(m.predict(&[0.0, 1.0]), 0);
    assert_eq!(m.predict(&[-3.0, 0.2]), 1);

    std::fs::write(&train, "1,0.5\n1,oops\n").unwrap();
    let bad = Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .args(["train", "svm"])
        .arg(&train)
        .arg("--out")
        .arg(&model)
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("train.csv:2: feature 1 `oops` is not a number"),
        "{err}"
    );
}
