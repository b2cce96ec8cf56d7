//! The reference OLOOP2 run (rk4 at 0.01 s, held noise) in a loop, for profilers:
//! `cargo run --release --example ref_run -- 20 [psd] [rk45|adams|gear]` (rk45: the
//! reference run with rk45 at rtol = atol = 1e-7 instead of rk4 at 0.01 s, as the rk45
//! bench; adams, gear: those methods at the same tolerances, as `campaigns/integrators.toml`;
//! `ctrl4`: closed by a controller of 4 states; `ctrl0`: of none).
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
        controller: std::env::args()
            .any(|a| a == "ctrl4")
            .then(ctrl4)
            .or_else(|| {
                // `ctrl0`: a controller of no states (a pure yaw-rate damper): the cost of
                // the closed-loop run's layout alone.
                std::env::args().any(|a| a == "ctrl0").then(|| {
                    beaver_mc::control::ControllerSpec::from_toml(
                        "[controller]\n[[controller.loop]]\nkind = \"yaw-damper\"\nk_r = 0.8\n",
                    )
                    .unwrap()
                })
            }),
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

/// `ctrl4`: the reference run closed by a controller of 4 states (altitude hold with
/// both integrators, a washed-out yaw damper, a lagged elevator; issue 34's cost).
fn ctrl4() -> beaver_mc::control::ControllerSpec {
    beaver_mc::control::ControllerSpec::from_toml(
        "[controller]\n[[controller.loop]]\nkind = \"altitude-hold\"\nk_h = 0.004\nk_i_h = 0.0002\nk_theta = 1.5\nk_q = 0.6\nk_i_theta = 0.3\n[[controller.loop]]\nkind = \"yaw-damper\"\nk_r = 0.8\nwashout_s = 2.0\n[controller.actuator.de_rad]\nlag_s = 0.1\n",
    )
    .unwrap()
}
