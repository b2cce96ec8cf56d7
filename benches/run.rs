//! The reference OLOOP2 run and a small campaign, end to end. Each bench checks its
//! result (status, gust variance in a wide plausibility band), so fast-but-wrong fails.

use beaver_mc::campaign::{execute, Campaign, ExecOptions, Shard};
use beaver_mc::integrate::{Method, Settings};
use beaver_mc::sim::{simulate_from, RunSpec, Status, CHANNELS};
use beaver_mc::stats::{Welch, WelchConfig};
use beaver_mc::trim::trim;
use criterion::{black_box, criterion_group, criterion_main, Criterion};

fn reference_run(c: &mut Criterion) {
    let base = RunSpec::default(); // CR4520, 60 s, OLOOP2 turbulence, held 0.01 s, 50 Hz
    let tp = trim(&beaver_mc::model::Beaver::fdc(), &base.trim).unwrap();
    let mut welch = Welch::new(WelchConfig::half_overlap(1024)).unwrap();
    let mut psd = vec![0.0; 513];
    for (label, integrator) in [
        ("rk4 0.01 s", Settings::fixed(Method::Rk4, 0.01)),
        ("rk45 rtol 1e-7", Settings::default()),
    ] {
        let spec = RunSpec {
            integrator,
            ..base.clone()
        };
        c.bench_function(
            &format!("run/OLOOP2 60 s {label} + PSD of all channels"),
            |b| {
                b.iter(|| {
                    let out = simulate_from(black_box(&spec), &tp).unwrap();
                    assert_eq!(out.status, Status::Completed);
                    let w = out.channel("wg_mps").unwrap();
                    let ms = w.iter().map(|x| x * x).sum::<f64>() / w.len() as f64;
                    assert!(ms > 0.2 && ms < 5.0, "wg mean square {ms}");
                    for ch in 1..CHANNELS.len() {
                        welch.psd_into(&out.channels[ch], 50.0, &mut psd);
                    }
                    psd[3]
                })
            },
        );
    }
}

fn campaign(c: &mut Criterion) {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/campaigns/quick.toml"))
            .unwrap();
    let text = text
        .replace("replicates = 4", "replicates = 50")
        .replace("block_size = 2", "block_size = 10");
    let camp = Campaign::parse(&text, "bench.toml").unwrap();
    let mut g = c.benchmark_group("campaign");
    g.sample_size(10);
    for threads in [1usize, 2] {
        g.bench_function(format!("100 runs x 20 s, {threads} thread(s)"), |b| {
            b.iter(|| {
                let out = std::env::temp_dir()
                    .join(format!("beaver-bench-{}-{threads}", std::process::id()));
                let _ = std::fs::remove_dir_all(&out);
                let opts = ExecOptions {
                    out: out.clone(),
                    threads: Some(threads),
                    shard: Shard::default(),
                    stop: None,
                    abort_after_blocks: None,
                    observer: None,
                };
                let s = execute(&camp, &opts).unwrap();
                assert_eq!(s.runs_by_status.get("completed"), Some(&100));
                std::fs::remove_dir_all(out).unwrap();
            })
        });
    }
    g.finish();
}

criterion_group!(benches, reference_run, campaign);
criterion_main!(benches);
