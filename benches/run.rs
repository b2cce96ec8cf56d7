//! The reference OLOOP2 run and a small campaign, end to end. Each bench checks its
//! result (status, gust variance in a wide plausibility band), so fast-but-wrong fails.

use beaver_mc::campaign::{execute, Campaign, ExecOptions};
use beaver_mc::integrate::{Method, Settings};
use beaver_mc::sim::{simulate_from, RunOutput, RunSpec, Status, CHANNELS};
use beaver_mc::trim::trim;
use beaver_mc::welch::{Welch, WelchConfig};
use criterion::{black_box, criterion_group, criterion_main, Criterion};

/// The run completed with a plausible gust intensity (fast-but-wrong fails); then the
/// Welch PSD of every channel, as a campaign computes it.
fn check_and_psd(out: &RunOutput, welch: &mut Welch, psd: &mut [f64]) -> f64 {
    assert_eq!(out.status, Status::Completed);
    let w = out.channel("wg_mps").unwrap();
    let ms = w.iter().map(|x| x * x).sum::<f64>() / w.len() as f64;
    assert!(ms > 0.2 && ms < 5.0, "wg mean square {ms}");
    for ch in 1..CHANNELS.len() {
        welch.psd_into(&out.channels[ch], 50.0, psd);
    }
    psd[3]
}

fn reference_run(c: &mut Criterion) {
    let base = RunSpec::default(); // CR4520, 60 s, OLOOP2 turbulence, held 0.01 s, 50 Hz
    let tp = trim(&beaver_mc::model::Beaver::fdc(), &base.trim).unwrap();
    let mut welch = Welch::new(WelchConfig::half_overlap(1024)).unwrap();
    let mut psd = vec![0.0; 513];
    // One RK4 step of aircraft + Dryden filters with held noise, amortised over the 6000
    // steps of a 60 s run recorded at 1 Hz (61 output samples, no PSD).
    let steps = RunSpec {
        integrator: Settings::fixed(Method::Rk4, 0.01),
        output_rate_hz: 1.0,
        ..base.clone()
    };
    c.bench_function(
        "run/6000 rk4 steps (aircraft + filters + held noise)",
        |b| {
            b.iter(|| {
                let out = simulate_from(black_box(&steps), &tp).unwrap();
                assert_eq!(out.status, Status::Completed);
                assert_eq!(out.stats.steps, 6000);
                out.channels[1][60]
            })
        },
    );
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
                    check_and_psd(&out, &mut welch, &mut psd)
                })
            },
        );
    }
}

/// The reference run, four replicates in SIMD lanes (each equal to its scalar run bit
/// for bit): time for the four, PSD of all channels of each included.
fn reference_run_lanes(c: &mut Criterion) {
    let base = RunSpec {
        integrator: Settings::fixed(Method::Rk4, 0.01),
        ..RunSpec::default()
    };
    let tp = trim(&beaver_mc::model::Beaver::fdc(), &base.trim).unwrap();
    let specs: Vec<RunSpec> = (0..4)
        .map(|r| RunSpec {
            replicate: r,
            ..base.clone()
        })
        .collect();
    let mut welch = Welch::new(WelchConfig::half_overlap(1024)).unwrap();
    let mut psd = vec![0.0; 513];
    c.bench_function(
        "run/OLOOP2 60 s rk4 0.01 s + PSD of all channels, 4 runs in lanes",
        |b| {
            b.iter(|| {
                let (outs, in_lanes) =
                    beaver_mc::sim::batch::simulate_many_counted(black_box(&specs), &tp).unwrap();
                assert_eq!(in_lanes, 4);
                outs.iter()
                    .map(|out| check_and_psd(out, &mut welch, &mut psd))
                    .sum::<f64>()
            })
        },
    );
}

fn campaign(c: &mut Criterion) {
    // 1000 runs: OLOOP2 at CR4520, 20 s at 50 Hz, rk4 and rk45 cells on held noise, 500
    // replicates each, default PSD channels, blocks of 50; trims, runs and Parquet.
    let text = r#"
[campaign]
name = "bench-1000"
seed = 7
replicates = 500
duration = 20.0
output_rate = 50.0
block_size = 50
[campaign.psd]
nperseg = 256
[turbulence]
preset = "oloop2"
noise_dt = 0.01
[integrator]
method = ["rk4", "rk45"]
step = 0.01
"#;
    let camp = Campaign::parse(text, "bench.toml").unwrap();
    assert_eq!(camp.n_runs(), 1000);
    let mut g = c.benchmark_group("campaign");
    g.sample_size(10);
    for threads in [1usize, 2] {
        g.bench_function(format!("1000 runs x 20 s, {threads} thread(s)"), |b| {
            b.iter(|| {
                let out = std::env::temp_dir()
                    .join(format!("beaver-bench-{}-{threads}", std::process::id()));
                let _ = std::fs::remove_dir_all(&out);
                let opts = ExecOptions::new(&out).threads(Some(threads));
                let s = execute(&camp, &opts).unwrap();
                assert_eq!(
                    s.runs_by_status.get(&beaver_mc::sim::Status::Completed),
                    Some(&1000)
                );
                std::fs::remove_dir_all(out).unwrap();
            })
        });
    }
    g.finish();
}

criterion_group!(benches, reference_run, reference_run_lanes, campaign);
criterion_main!(benches);
