//! The reference OLOOP2 run, four replicates in SIMD lanes, in a loop, for profilers:
//! `cargo run --release --example ref_lanes -- 5 [psd] [rk45]` (`rk45`: the thesis'
//! integrator, rtol = atol = 1e-7, each lane with its own steps; else rk4 at 0.01 s;
//! `ctrl4`: closed by a controller of 4 states, fixed step only).
use beaver_mc::integrate::{Method, Settings};
use beaver_mc::sim::batch::simulate_many_counted;
use beaver_mc::sim::RunSpec;
fn main() {
    // `… N psd` also computes the Welch PSD (nperseg 1024) of every channel, as the
    // reference-run bench does.
    let with_psd = std::env::args().skip(2).any(|a| a == "psd");
    let rk45 = std::env::args().skip(2).any(|a| a == "rk45");
    let mut welch =
        beaver_mc::welch::Welch::new(beaver_mc::welch::WelchConfig::half_overlap(1024)).unwrap();
    let mut psd = vec![0.0; 513];
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let base = RunSpec {
        integrator: if rk45 {
            Settings::default()
        } else {
            Settings::fixed(Method::Rk4, 0.01)
        },
        controller: std::env::args().any(|a| a == "ctrl4").then(ctrl4),
        ..RunSpec::default()
    };
    let tp = beaver_mc::trim::trim(&beaver_mc::model::Beaver::fdc(), &base.trim).unwrap();
    let t0 = std::time::Instant::now();
    let mut acc = 0.0;
    for k in 0..n {
        let specs: Vec<RunSpec> = (0..4)
            .map(|r| RunSpec {
                replicate: (4 * k + r) as u64,
                ..base.clone()
            })
            .collect();
        let (outs, lanes) = simulate_many_counted(&specs, &tp).unwrap();
        assert_eq!(lanes, 4);
        acc += outs[3].channels[1][100];
        if with_psd {
            for out in &outs {
                for ch in &out.channels[1..] {
                    welch.psd_into(ch, 50.0, &mut psd);
                    acc += psd[3];
                }
            }
        }
    }
    println!(
        "{:.2} ms per run ({acc})",
        t0.elapsed().as_secs_f64() * 1e3 / (4 * n) as f64
    );
}

/// `ctrl4`: the reference run closed by a controller of 4 states (altitude hold with
/// both integrators, a washed-out yaw damper, a lagged elevator; issue 34's cost).
fn ctrl4() -> beaver_mc::control::ControllerSpec {
    beaver_mc::control::ControllerSpec::from_toml(
        "[controller]\n[[controller.loop]]\nkind = \"altitude-hold\"\nk_h = 0.004\nk_i_h = 0.0002\nk_theta = 1.5\nk_q = 0.6\nk_i_theta = 0.3\n[[controller.loop]]\nkind = \"yaw-damper\"\nk_r = 0.8\nwashout_s = 2.0\n[controller.actuator.de_rad]\nlag_s = 0.1\n",
    )
    .unwrap()
}
