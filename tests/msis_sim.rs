//! The scanning-sonar chain on the simulator: SNR, wall candidates and features from
//! `graphs/msis_features.toml`, then an SVM trained on one seed and tested on another.

mod common;

use sonarflow_operators::classify::grid::{grid_search, read_samples_csv, Grid, KernelFamily};
use std::path::Path;
use std::process::Command;

fn features(seed: u64, out: &Path) -> (Vec<Vec<f64>>, Vec<i32>) {
    // One lap of the basin at twice the speed: about 2000 beams.
    let status = Command::new(env!("CARGO_BIN_EXE_sonarflow"))
        .args(["run", "graphs/msis_features.toml", "--quiet"])
        .args(["--set", &format!("vars.seed={seed}")])
        .args(["--set", &format!("vars.out={}", out.display())])
        .args(["--set", "sim.speed_m_s=0.6"])
        .status()
        .unwrap();
    assert!(status.success());
    let file = out.join(format!("features_seed{seed}.csv"));
    let text = std::fs::read_to_string(&file).unwrap();
    read_samples_csv(&text, &file.display().to_string()).unwrap()
}

#[test]
fn an_svm_trained_on_one_seed_separates_walls_on_another() {
    let out = common::Scratch::new("msis");
    let (x, y) = features(1, &out);
    let (tx, ty) = features(2, &out);
    let walls = y.iter().filter(|&&l| l == 1).count();
    let others = y.len() - walls;
    assert!(walls > 200 && others > 50, "{walls} walls, {others} others");
    // A small grid around grid.py's usual optimum keeps the test quick.
    let grid = Grid {
        log2_c: vec![1.0, 5.0],
        log2_gamma: vec![-3.0, 1.0],
        folds: 3,
        seed: 1,
        ..Grid::default()
    };
    let subset: Vec<usize> = (0..x.len()).step_by(3).collect();
    let sx: Vec<Vec<f64>> = subset.iter().map(|&i| x[i].clone()).collect();
    let sy: Vec<i32> = subset.iter().map(|&i| y[i]).collect();
    let (_, model) = grid_search(&sx, &sy, KernelFamily::Rbf, &grid).unwrap();
    let right = tx
        .iter()
        .zip(&ty)
        .filter(|(p, l)| model.predict(p) == **l)
        .count();
    let accuracy = right as f64 / tx.len() as f64;
    let majority = ty
        .iter()
        .filter(|&&l| l == 1)
        .count()
        .max(ty.iter().filter(|&&l| l != 1).count()) as f64
        / ty.len() as f64;
    println!(
        "held-out accuracy {accuracy:.4} on {} candidates (always-wall would score {majority:.4})",
        tx.len()
    );
    assert!(
        accuracy > majority + 0.05,
        "{accuracy} vs majority {majority}"
    );
}
