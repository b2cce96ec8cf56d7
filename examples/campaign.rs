//! A campaign from Rust: parse a spec, run it with progress, analyse the dataset.
//!
//! `cargo run --release --example campaign [campaigns/quick.toml] [OUT_DIR]`

use beaver_mc::analysis::{analyze, AnalyzeOptions};
use beaver_mc::campaign::{execute, Campaign, ExecOptions, Observer};
use beaver_mc::sim::Status;
use std::sync::atomic::{AtomicU64, Ordering};

/// Counts finished runs (the library never prints; observers hear of progress).
struct Count(AtomicU64);

impl Observer for Count {
    fn run_done(&self, _status: Status) {
        self.0.fetch_add(1, Ordering::Relaxed);
    }
}

fn main() -> Result<(), beaver_mc::Error> {
    let mut args = std::env::args().skip(1);
    let spec = args.next().unwrap_or_else(|| "campaigns/quick.toml".into());
    let out = args.next().unwrap_or_else(|| "out/example-campaign".into());
    let campaign = Campaign::load(spec.as_ref())?;
    println!(
        "{}: {} cells x {} replicates = {} runs",
        campaign.spec.campaign.name,
        campaign.n_cells(),
        campaign.spec.campaign.replicates,
        campaign.n_runs()
    );
    let count = Count(AtomicU64::new(0));
    let opts = ExecOptions::new(&out).observer(Some(&count));
    let summary = execute(&campaign, &opts)?;
    println!(
        "{} runs here, {} blocks committed of {}",
        count.0.load(Ordering::Relaxed),
        summary.dataset_blocks_committed,
        summary.dataset_blocks_total
    );
    let a = analyze(out.as_ref(), &AnalyzeOptions::default())?;
    for r in a.results.iter().filter(|r| r.verdict.is_some()) {
        let v = r.verdict.as_ref().expect("judged");
        println!(
            "cell {} {:>10} {:>8}: {}",
            r.cell_index,
            r.channel,
            r.kind.name(),
            if v.pass { "PASS" } else { "FAIL" }
        );
    }
    println!("overall: {}", if a.pass { "PASS" } else { "FAIL" });
    Ok(())
}
