//! Time of one library call of `simulate` for the settings of `scripts/bench_python.py`
//! (the Python package's overhead is measured against it): prints the median over
//! rounds of the mean over `N` calls, in µs.
//!
//! `cargo run --release --example sim_call -- '{"duration": 0.2, ...}' N`
use beaver_mc::sim::SimSettings;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let settings: serde_json::Value =
        serde_json::from_str(args.get(1).map_or("{}", String::as_str)).expect("settings JSON");
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(200);
    let mut rounds = vec![];
    for _ in 0..5 {
        let t0 = std::time::Instant::now();
        for _ in 0..n {
            // The same path as the package: settings parsed, the spec built, the run made.
            let spec = SimSettings::from_json(&settings, "bench")
                .and_then(|s| s.run_spec())
                .expect("settings");
            let out = beaver_mc::simulate(&spec).expect("run");
            std::hint::black_box(&out);
        }
        rounds.push(t0.elapsed().as_secs_f64() / n as f64 * 1e6);
    }
    rounds.sort_by(f64::total_cmp);
    println!("{:.2}", rounds[rounds.len() / 2]);
}
