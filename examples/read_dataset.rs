//! Read a campaign dataset with the typed reader: its campaign, the runs by status and
//! each cell's mean gust variance (docs/dataset.md describes the format).
//!
//! `cargo run --release --example read_dataset -- out/quick`

use beaver_mc::campaign::Campaign;
use beaver_mc::dataset::reader::Dataset;
use beaver_mc::sim::GUST_CHANNELS;
use std::collections::BTreeMap;

fn main() -> Result<(), beaver_mc::Error> {
    let dir = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "out/quick".into());
    let dir = std::path::PathBuf::from(dir);
    let ds = Dataset::open(&dir)?;
    let c = &Campaign::from_manifest(&ds.manifest, &dir.join("manifest.json"))?;
    println!(
        "{}: {}/{} blocks committed, {} cells",
        c.spec.campaign.name,
        ds.markers.len(),
        c.n_blocks(),
        c.n_cells()
    );
    let runs = ds.runs(&GUST_CHANNELS)?;
    let mut by_status: BTreeMap<&str, usize> = BTreeMap::new();
    for r in runs.values() {
        *by_status.entry(r.status.name()).or_default() += 1;
    }
    println!("runs by status: {by_status:?}");
    for cell in &c.cells {
        let done: Vec<_> = runs
            .values()
            .filter(|r| r.cell == cell.cell_index && r.completed())
            .collect();
        let var = |g: &str| done.iter().map(|r| r.stats[g].1).sum::<f64>() / done.len() as f64;
        println!(
            "cell {} ({}, {}, {}): var ug {:.4}, vg {:.4}, wg {:.4} m²/s² over {} runs",
            cell.cell_index,
            cell.integrator.name(),
            cell.noise.name(),
            cell.filter.name(),
            var("ug_mps"),
            var("vg_mps"),
            var("wg_mps"),
            done.len()
        );
    }
    Ok(())
}
