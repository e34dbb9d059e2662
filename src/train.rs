//! `sonarflow train svm`: grid search, cross-validation and a JSON model, with the held-out
//! confusion matrix and per-class measures when a test set is given.

use clap::{Args, ValueEnum};
use sonarflow_operators::classify::confusion::Confusion;
use sonarflow_operators::classify::grid::{
    grid_search, read_samples_csv, Grid, GridPoint, KernelFamily,
};
use sonarflow_operators::classify::svm::{Model, ScalingKind};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Args)]
pub struct SvmArgs {
    /// CSV samples: `label,feature1,feature2,...` per line (a header line is skipped).
    data: PathBuf,
    /// Where to write the model (JSON).
    #[arg(long)]
    out: PathBuf,
    #[arg(long, value_enum, default_value_t = SvmKernel::Rbf)]
    kernel: SvmKernel,
    #[arg(long, default_value_t = 5)]
    folds: usize,
    /// Seed of the fold assignment.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Held-out CSV samples to report the model's accuracy (and confusion matrix) on.
    #[arg(long)]
    test: Option<PathBuf>,
    /// Feature scaling: `min-max` (svm-scale's [−1, 1]) or `mean-2sd:N` (the first N features
    /// less their mean over twice their standard deviation, the others as they are: the
    /// pillar paper's).
    #[arg(long, default_value = "min-max", value_parser = parse_scaling)]
    scaling: ScalingKind,
    /// Exponents of 2 for C to try, comma-separated (default grid.py's −5, −3, …, 15).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    log2_c: Vec<f64>,
    /// Exponents of 2 for γ to try, comma-separated (default grid.py's 3, 1, …, −15).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    log2_gamma: Vec<f64>,
}

#[derive(Clone, Copy, ValueEnum)]
enum SvmKernel {
    Linear,
    Poly,
    Rbf,
}

fn parse_scaling(s: &str) -> Result<ScalingKind, String> {
    if s == "min-max" {
        return Ok(ScalingKind::MinMax);
    }
    let dims = s
        .strip_prefix("mean-2sd:")
        .and_then(|n| n.parse::<usize>().ok())
        .ok_or_else(|| format!("`{s}`: `min-max` or `mean-2sd:N`"))?;
    Ok(ScalingKind::MeanTwoSd { dims })
}

fn read(path: &Path) -> Result<(Vec<Vec<f64>>, Vec<i32>), String> {
    std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read `{}`: {e}", path.display()))
        .and_then(|t| read_samples_csv(&t, &path.display().to_string()))
}

fn report_best(tried: &[GridPoint], model: &Model, samples: usize, folds: usize) {
    let best = tried.iter().fold(None::<&GridPoint>, |b, p| match b {
        Some(b) if p.accuracy <= b.accuracy => Some(b),
        _ => Some(p),
    });
    if let Some(b) = best {
        let gamma = b
            .gamma
            .map(|g| format!(", gamma = 2^{:.0}", g.log2()))
            .unwrap_or_default();
        println!(
            "{samples} samples, {} classes; best of {} settings: C = 2^{:.0}{gamma}, {folds}-fold accuracy {:.4}",
            model.labels.len(),
            tried.len(),
            b.c.log2(),
            b.accuracy
        );
    }
}

/// The held-out accuracy, and for more than two classes the confusion matrix with eqs. 43-45.
fn report_test(model: &Model, tx: &[Vec<f64>], ty: &[i32]) {
    let mut labels = model.labels.clone();
    labels.sort_unstable();
    let mut c = Confusion::new(&labels);
    for (p, l) in tx.iter().zip(ty) {
        c.add(*l, model.predict(p));
    }
    let right = (0..c.labels.len()).map(|k| c.counts[k][k]).sum::<u64>();
    println!(
        "held-out accuracy {:.4} ({right} of {})",
        c.accuracy(),
        tx.len()
    );
    if model.labels.len() > 2 {
        println!("\n{}", c.markdown(|l| l.to_string()));
    }
}

pub fn svm(a: &SvmArgs) -> ExitCode {
    let (x, y) = match read(&a.data) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let family = match a.kernel {
        SvmKernel::Linear => KernelFamily::Linear,
        SvmKernel::Poly => KernelFamily::Polynomial {
            degree: 3,
            coef0: 0.0,
        },
        SvmKernel::Rbf => KernelFamily::Rbf,
    };
    let mut grid = Grid {
        folds: a.folds,
        seed: a.seed,
        scaling: a.scaling,
        ..Grid::default()
    };
    if !a.log2_c.is_empty() {
        grid.log2_c = a.log2_c.clone();
    }
    if !a.log2_gamma.is_empty() {
        grid.log2_gamma = a.log2_gamma.clone();
    }
    let (tried, model) = match grid_search(&x, &y, family, &grid) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {}: {e}", a.data.display());
            return ExitCode::from(2);
        }
    };
    report_best(&tried, &model, x.len(), a.folds);
    if let Some(t) = &a.test {
        match read(t) {
            Ok((tx, ty)) => report_test(&model, &tx, &ty),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        }
    }
    let json = serde_json::to_string_pretty(&model).unwrap_or_default();
    if let Err(e) = std::fs::write(&a.out, json) {
        eprintln!("error: cannot write `{}`: {e}", a.out.display());
        return ExitCode::from(1);
    }
    println!("wrote {}", a.out.display());
    ExitCode::SUCCESS
}
