//! Shared helpers: the FDC reference data.

use beaver_mc::model::Vec12;
use serde_json::Value;

/// The FDC reference file (tests/data/fdc_reference.json).
pub fn fdc() -> Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/fdc_reference.json");
    serde_json::from_str(&std::fs::read_to_string(path).expect("reference file")).unwrap()
}

pub fn vec12(v: &Value) -> Vec12 {
    let a: Vec<f64> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(a.len(), 12);
    Vec12::from_column_slice(&a)
}

/// FDC u = [uaero (4), uprop (2), 6 zero wind inputs].
pub fn fdc_u(entry: &Value) -> Vec12 {
    let mut u = Vec12::zeros();
    for (i, x) in entry["uaero"].as_array().unwrap().iter().enumerate() {
        u[i] = x.as_f64().unwrap();
    }
    for (i, x) in entry["uprop"].as_array().unwrap().iter().enumerate() {
        u[4 + i] = x.as_f64().unwrap();
    }
    u
}

pub fn mat12(v: &Value) -> nalgebra::SMatrix<f64, 12, 12> {
    let rows = v.as_array().unwrap();
    nalgebra::SMatrix::<f64, 12, 12>::from_fn(|i, j| rows[i][j].as_f64().unwrap())
}

/// Run campaign `c` into `out` (removed first), one process, 2 threads.
pub fn run_fresh(
    c: &beaver_mc::campaign::Campaign,
    out: &std::path::Path,
) -> beaver_mc::campaign::Summary {
    let _ = std::fs::remove_dir_all(out);
    let opts = beaver_mc::campaign::ExecOptions::new(out).threads(Some(2));
    beaver_mc::campaign::execute(c, &opts).unwrap()
}

/// Every batch of a dataset's `runs/` table, parts in name order.
pub fn runs_table(dir: &std::path::Path) -> Vec<arrow_array::RecordBatch> {
    let mut parts: Vec<_> = std::fs::read_dir(dir.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    parts.sort();
    parts
        .iter()
        .flat_map(|p| beaver_mc::dataset::parquet::read_parquet(p).unwrap().0)
        .collect()
}

/// A fresh (emptied) temporary directory for test `name` of this process.
pub fn fresh_tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("beaver-it-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// With σ × 1.1 (1.1 m/s on every axis, L = 150 m) in the theory, every gust verdict of
/// the cells `cells` of the dataset `out` fails — and each has `per_cell` of them.
pub fn assert_sigma_x_1_1_fails(out: &std::path::Path, cells: &[u64], per_cell: usize) {
    use beaver_mc::analysis::{analyze, AnalyzeOptions, VerdictKind};
    let wrong = analyze(
        out,
        &AnalyzeOptions::default().theory_override(Some(
            beaver_mc::turbulence::DrydenParams::new([1.1; 3], [150.0; 3], Default::default())
                .unwrap(),
        )),
    )
    .unwrap();
    let judged: Vec<_> = wrong
        .results
        .iter()
        .filter(|r| cells.contains(&r.cell_index) && r.kind == VerdictKind::Gust)
        .collect();
    assert_eq!(judged.len(), per_cell * cells.len());
    for r in judged {
        let v = r.verdict.as_ref().unwrap();
        assert!(
            !v.pass,
            "cell {} {}: σ × 1.1 passed",
            r.cell_index, r.channel
        );
    }
}

/// Say, in the test output even when it is captured (written to the process' stderr, not
/// through `eprintln!`), that `test` did not exercise what it is named after.
pub fn not_exercised(test: &str, why: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "{test}: {why}");
}
