//! Our SMO solver against libsvm itself (through scikit-learn's `SVC`, which wraps libsvm),
//! on the same problems: dual coefficients, ρ and decision values.

mod common;

use sonarflow_operators::classify::svm::{solve, Kernel, TrainParams};
use std::process::Command;

/// A deterministic, overlapping two-class problem in 3-D.
fn problem() -> (Vec<Vec<f64>>, Vec<f64>, Vec<Vec<f64>>) {
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let mut x = Vec::new();
    let mut y = Vec::new();
    for k in 0..80 {
        let label = if k % 2 == 0 { 1.0 } else { -1.0 };
        let c = 0.35 * label;
        x.push(vec![c + next() * 0.6, -c + next() * 0.6, next() * 0.5]);
        y.push(label);
    }
    let test = (0..20).map(|_| vec![next(), next(), next()]).collect();
    (x, y, test)
}

fn compare(kernel: Kernel, name: &str, c: f64) {
    let Ok(python) = std::env::var("SONARFLOW_PYTHON") else {
        println!(
            "skipping: SONARFLOW_PYTHON is not set (.ci/run sets it to a venv with scikit-learn)"
        );
        return;
    };
    let (x, y, test) = problem();
    let (gamma, coef0, degree) = match kernel {
        Kernel::Linear => (1.0, 0.0, 3),
        Kernel::Polynomial {
            gamma,
            coef0,
            degree,
        } => (gamma, coef0, degree),
        Kernel::Rbf { gamma } => (gamma, 0.0, 3),
    };
    let scratch = common::Scratch::new(&format!("svm-{name}"));
    let file = scratch.join("problem.json");
    let body = serde_json::json!({
        "x": x, "y": y, "test": test, "kernel": name, "gamma": gamma, "coef0": coef0,
        "degree": degree, "c": c,
    });
    std::fs::write(&file, body.to_string()).unwrap();
    let out = Command::new(python)
        .arg("tests/python/libsvm_check.py")
        .arg(&file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let theirs: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();

    let xs: Vec<&[f64]> = x.iter().map(Vec::as_slice).collect();
    let ours = solve(&xs, &y, &TrainParams::new(kernel, c));
    // Both stop at a violation below 1e-3, so they agree to about that.
    let tol = 2e-2 * c.max(1.0);
    let mut support = 0;
    let mut worst: f64 = 0.0;
    for (i, (a, yy)) in ours.alpha.iter().zip(&y).enumerate() {
        let want = theirs["coef"][i].as_f64().unwrap();
        worst = worst.max((a * yy - want).abs());
        assert!(
            (a * yy - want).abs() < tol,
            "{name}: coefficient {i}: ours {} libsvm {want}",
            a * yy
        );
        support += (want != 0.0) as usize;
    }
    assert!(support > 4, "{name}: a problem with some support vectors");
    println!("{name}: {support} support vectors, largest coefficient difference {worst:.2e}");
    let rho = theirs["rho"].as_f64().unwrap();
    assert!(
        (ours.rho - rho).abs() < 1e-2,
        "{name}: rho {} vs {rho}",
        ours.rho
    );
    for (t, p) in test.iter().enumerate() {
        let f: f64 = xs
            .iter()
            .zip(&ours.alpha)
            .zip(&y)
            .map(|((v, a), yy)| a * yy * kernel.eval(v, p))
            .sum::<f64>()
            - ours.rho;
        let want = theirs["decision"][t].as_f64().unwrap();
        assert!(
            (f - want).abs() < 2e-2,
            "{name}: decision {t}: {f} vs {want}"
        );
    }
}

#[test]
fn linear_kernel_matches_libsvm() {
    compare(Kernel::Linear, "linear", 1.0);
}

#[test]
fn rbf_kernel_matches_libsvm() {
    compare(Kernel::Rbf { gamma: 0.8 }, "rbf", 2.0);
}

#[test]
fn polynomial_kernel_matches_libsvm() {
    compare(
        Kernel::Polynomial {
            gamma: 0.5,
            coef0: 1.0,
            degree: 3,
        },
        "poly",
        0.5,
    );
}
