//! `beaver-mc verify`: the integrity check of a dataset alone.

use anyhow::Result;
use beaver_mc::dataset::integrity::check_dataset;
use beaver_mc::dataset::reader::Dataset;
use clap::Args;
use std::path::PathBuf;

/// Arguments of `verify`.
#[derive(Debug, Args)]
pub struct VerifyArgs {
    /// Dataset folder written by `beaver-mc run`.
    dir: PathBuf,
    /// Print the problems as JSON.
    #[arg(long)]
    json: bool,
}

/// Run `verify`: exit 0 when every committed part is the one its marker records (and no
/// uncommitted part sits among them), 1 when the dataset is damaged, 2 when `DIR` is not
/// a dataset.
pub fn run_verify(a: &VerifyArgs) -> Result<u8> {
    // Not a dataset (no folder, or no manifest in it): exit 2, as bad input.
    let manifest = a.dir.join("manifest.json");
    if !a.dir.is_dir() || std::fs::symlink_metadata(&manifest).is_err() {
        anyhow::bail!(
            "{}: not a dataset (not a folder with a manifest.json)",
            a.dir.display()
        );
    }
    let ds = match Dataset::open(&a.dir) {
        Ok(ds) => ds,
        // A manifest or marker that cannot be read as one is damage.
        Err(e) => {
            let problem = e.to_string();
            if a.json {
                outln!(
                    "{}",
                    serde_json::to_string_pretty(&serde_json::json!({
                        "dir": a.dir, "intact": false,
                        "problems": [{"block": null, "problem": problem, "fatal": true}],
                    }))?
                );
            } else {
                outln!("damaged: {problem}");
                outln!("{}: unreadable: damaged", a.dir.display());
            }
            return Ok(1);
        }
    };
    let problems = check_dataset(&a.dir)?;
    let fatal = problems
        .iter()
        .flat_map(|(_, d)| d.iter())
        .filter(|d| d.is_fatal())
        .count();
    let parts: usize = ds.markers.values().map(|m| m.parts.len()).sum();
    if a.json {
        let list: Vec<serde_json::Value> = problems
            .iter()
            .flat_map(|(b, ds)| {
                ds.iter().map(move |d| {
                    serde_json::json!({
                        "block": (*b != u64::MAX).then_some(*b),
                        "problem": super::advice::damage(d),
                        "fatal": d.is_fatal(),
                    })
                })
            })
            .collect();
        outln!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "dir": a.dir, "blocks_committed": ds.markers.len(),
                "blocks_total": ds.n_blocks, "parts": parts,
                "intact": fatal == 0, "problems": list,
            }))?
        );
    } else {
        for d in problems.iter().flat_map(|(_, d)| d.iter()) {
            let tag = if d.is_fatal() { "damaged" } else { "note" };
            outln!("{tag}: {}", super::advice::damage(d));
        }
        outln!(
            "{}: {} of {} blocks committed, {parts} parts: {}",
            a.dir.display(),
            ds.markers.len(),
            ds.n_blocks,
            if fatal == 0 {
                "intact".to_string()
            } else {
                format!("{fatal} problems")
            }
        );
    }
    Ok(if fatal == 0 { 0 } else { 1 })
}
