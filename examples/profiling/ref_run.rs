//! The reference OLOOP2 run (rk4 at 0.01 s, held noise) in a loop, for profilers:
//! `cargo run --release --example ref_run -- 20 [psd] [rk45|adams|gear]` (rk45: the
//! reference run with rk45 at rtol = atol = 1e-7 instead of rk4 at 0.01 s, as the rk45
//! bench; adams, gear: those methods at the same tolerances, as `campaigns/integrators.toml`).
use beaver_mc::integrate::{Method, Settings};
use beaver_mc::sim::{simulate_from, RunSpec};
fn main() {
    // `… N psd` also computes the Welch PSD (nperseg 1024) of every channel, as the
    // reference-run bench does.
    let with_psd = std::env::args().nth(2).as_deref() == Some("psd");
    let mut welch =
        beaver_mc::welch::Welch::new(beaver_mc::welch::WelchConfig::half_overlap(1024)).unwrap();
    let mut psd = vec![0.0; 513];
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let adaptive = std::env::args()
        .skip(2)
        .find_map(|a| a.parse::<Method>().ok())
        .filter(|m| !m.is_fixed_step());
    let spec = RunSpec {
        integrator: match adaptive {
            Some(m) => Settings::adaptive(m, 1e-7, 1e-7),
            None => Settings::fixed(Method::Rk4, 0.01),
        },
        ..RunSpec::default()
    };
    let tp = beaver_mc::trim::trim(&beaver_mc::model::Beaver::fdc(), &spec.trim).unwrap();
    let t0 = std::time::Instant::now();
    let mut acc = 0.0;
    for r in 0..n {
        let out = simulate_from(
            &RunSpec {
                replicate: r as u64,
                ..spec.clone()
            },
            &tp,
        )
        .unwrap();
        acc += out.channels[1][100];
        if with_psd {
            for ch in &out.channels[1..] {
                welch.psd_into(ch, 50.0, &mut psd);
                acc += psd[3];
            }
        }
    }
    println!(
        "{:.2} ms per run ({acc})",
        t0.elapsed().as_secs_f64() * 1e3 / n as f64
    );
}
