//! prop_*: model and trim properties that must hold everywhere.

use beaver_mc::linearize::linearize;
use beaver_mc::model::state::{iu, ix};
use beaver_mc::model::{Beaver, BetaDotMode, Vec12};
use beaver_mc::trim::{trim, TrimSpec, Vertical, TRIM_TOLERANCE};
use beaver_mc::Error;

fn cr4520() -> (Vec12, Vec12) {
    let t = trim(&Beaver::fdc(), &TrimSpec::default()).unwrap();
    (t.x.to_vector(), t.u.to_vector())
}

#[test]
fn prop_trim_is_an_equilibrium_over_a_grid() {
    let model = Beaver::fdc();
    let mut n = 0;
    for v in [35.0, 40.0, 45.0, 50.0, 55.0] {
        for h in [0.0, 609.6, 1828.8, 3048.0] {
            for gamma in [-0.05, 0.0, 0.03] {
                for df in [0.0, 0.1745] {
                    let spec = TrimSpec {
                        v_mps: v,
                        h_m: h,
                        df_rad: df,
                        vertical: Vertical::Gamma(gamma),
                        ..TrimSpec::default()
                    };
                    let t = match trim(&model, &spec) {
                        Ok(t) => t,
                        // A climb the engine cannot give at altitude is a legitimate outcome.
                        Err(Error::TrimImpossible { limit }) => {
                            assert!(gamma > 0.0, "{spec:?}: {limit}");
                            continue;
                        }
                        Err(e) => panic!("{spec:?}: {e}"),
                    };
                    let xd = model.derivatives(&t.x.to_vector(), &t.u.to_vector());
                    for i in 0..9 {
                        assert!(xd[i].abs() <= TRIM_TOLERANCE, "{spec:?} row {i}: {}", xd[i]);
                    }
                    // Rate of climb is V sin γ; wings level with β ≠ 0 the track is off the
                    // heading (ψ = 0) by the sideslip: ẏe = V sin β.
                    assert!((xd[ix::H] - v * gamma.sin()).abs() < 1e-9, "{spec:?}");
                    assert!(
                        (xd[ix::YE] - v * t.x.beta_rad.sin()).abs() < 1e-9,
                        "{spec:?}"
                    );
                    n += 1;
                }
            }
        }
    }
    assert!(n >= 100, "only {n} trims succeeded");
}

#[test]
fn prop_constant_wind_changes_only_navigation_rates() {
    let model = Beaver::fdc();
    let (x, u0) = cr4520();
    let f0 = model.derivatives(&x, &u0);
    let mut u = u0;
    u[iu::UW] = -5.0;
    u[iu::VW] = 3.0;
    u[iu::WW] = 1.5;
    let f = model.derivatives(&x, &u);
    for i in 0..9 {
        assert_eq!(
            f[i], f0[i],
            "row {i} changed by a constant wind with p=q=r=0"
        );
    }
    // Navigation uses ground speed: the body-axis wind rotated to Earth axes adds on.
    let (th, _) = (x[ix::THETA], 0.0);
    let dxe = -5.0 * th.cos() + 1.5 * th.sin();
    let dh = -5.0 * th.sin() - 1.5 * th.cos();
    assert!((f[ix::XE] - f0[ix::XE] - dxe).abs() < 1e-12);
    assert!((f[ix::YE] - f0[ix::YE] - 3.0).abs() < 1e-12);
    assert!((f[ix::H] - f0[ix::H] - dh).abs() < 1e-12);
}

/// docs/design/model.md §6.1/§6.3: ∂V̇/∂u̇w = −cosα cosβ and ∂β̇/∂v̇w = −(cosβ/V)/(1 − ρSbCYβ̇cosβ/4m).
#[test]
fn prop_wind_rate_columns_match_analytic_derivatives() {
    let model = Beaver::fdc();
    let (x, u) = cr4520();
    let lin = linearize(&model, &x, &u);
    let (a, b) = (x[ix::ALPHA], x[ix::BETA]);
    assert!((lin.b[(ix::V, iu::UWDOT)] + a.cos() * b.cos()).abs() < 1e-9);
    let rho = beaver_mc::model::atmosphere::atmosphere(x[ix::H]).rho_kgm3;
    use beaver_mc::model::params::*;
    let corr = 1.0 - rho * S_M2 * B_M * aero::CYBDOT * b.cos() / (4.0 * MASS_KG);
    assert!((lin.b[(ix::BETA, iu::VWDOT)] + b.cos() / x[ix::V] / corr).abs() < 1e-9);
    // The FDC value quoted in docs/design/model.md §6.3.
    assert!((lin.b[(ix::BETA, iu::VWDOT)] + 0.0220687).abs() < 5e-7);
}

#[test]
fn prop_betadot_modes_differ_only_where_documented() {
    let (x, mut u) = cr4520();
    u[iu::VWDOT] = 0.5; // excite β̇
    let fdc = Beaver {
        betadot_mode: BetaDotMode::Fdc,
    }
    .derivatives(&x, &u);
    let none = Beaver {
        betadot_mode: BetaDotMode::None,
    }
    .derivatives(&x, &u);
    let exact = Beaver {
        betadot_mode: BetaDotMode::Exact,
    }
    .derivatives(&x, &u);
    for i in 0..12 {
        if i != ix::BETA {
            assert_eq!(fdc[i], none[i], "row {i}");
        }
        if i != ix::BETA && i != ix::V {
            assert_eq!(fdc[i], exact[i], "row {i}");
        }
    }
    assert_eq!(fdc[ix::BETA], exact[ix::BETA]);
    let ratio = fdc[ix::BETA] / none[ix::BETA];
    assert!(
        (ratio - 1.0 / 1.0069).abs() < 2e-4,
        "xdotcorr factor {ratio}"
    ); // docs/design/model.md §6.3
    assert!(exact[ix::V] != fdc[ix::V]);
}

#[test]
fn prop_zero_sideslip_trim_banks_slightly() {
    let model = Beaver::fdc();
    let t = trim(
        &model,
        &TrimSpec {
            zero_sideslip: true,
            ..TrimSpec::default()
        },
    )
    .unwrap();
    assert_eq!(t.x.beta_rad, 0.0);
    assert!(
        t.x.phi_rad.abs() > 1e-4 && t.x.phi_rad.abs() < 0.1,
        "phi {}",
        t.x.phi_rad
    );
    assert!(t.residual <= TRIM_TOLERANCE);
    let xd = model.derivatives(&t.x.to_vector(), &t.u.to_vector());
    assert!(xd[ix::PSI].abs() < 1e-12 && xd[ix::H].abs() < 1e-9);
}

#[test]
fn prop_coordinated_turn_trim() {
    let model = Beaver::fdc();
    for rate in [0.05, -0.1] {
        let t = trim(
            &model,
            &TrimSpec {
                turn_rate_radps: rate,
                ..TrimSpec::default()
            },
        )
        .unwrap();
        let x = t.x.to_vector();
        let e = model.evaluate(&x, &t.u.to_vector());
        assert!(t.residual <= TRIM_TOLERANCE);
        assert!((e.xdot[ix::PSI] - rate).abs() < 1e-12);
        assert!(e.xdot[ix::THETA].abs() < 1e-12 && e.xdot[ix::PHI].abs() < 1e-12);
        assert!(e.xdot[ix::H].abs() < 1e-9);
        // Bank to the inside of the turn, roughly tanφ = ψ̇V/g; side force small (coordinated).
        let g = beaver_mc::model::atmosphere::gravity(x[ix::H]);
        let phi_ideal = (rate * 45.0 / g).atan();
        assert!(
            (t.x.phi_rad - phi_ideal).abs() < 0.02 * phi_ideal.abs() + 0.005,
            "phi {} vs {}",
            t.x.phi_rad,
            phi_ideal
        );
        assert!(e.ny_g.abs() < 0.01, "ny {}", e.ny_g);
        assert!(e.nz_g > 1.0);
    }
}

#[test]
fn prop_bad_inputs_give_errors_not_panics() {
    let model = Beaver::fdc();
    let base = TrimSpec::default();
    let bad = [
        TrimSpec { v_mps: 0.0, ..base },
        TrimSpec {
            v_mps: -10.0,
            ..base
        },
        TrimSpec {
            v_mps: f64::NAN,
            ..base
        },
        TrimSpec {
            h_m: f64::INFINITY,
            ..base
        },
        TrimSpec { h_m: -5.0, ..base },
        TrimSpec {
            vertical: Vertical::Pz(50.0),
            ..base
        },
        TrimSpec {
            vertical: Vertical::Pz(f64::NAN),
            ..base
        },
        TrimSpec {
            vertical: Vertical::Gamma(0.3),
            ..base
        },
        TrimSpec {
            vertical: Vertical::Gamma(-0.45),
            ..base
        },
        TrimSpec {
            n_rpm: 5000.0,
            ..base
        },
        TrimSpec { v_mps: 5.0, ..base },
        TrimSpec {
            v_mps: 200.0,
            ..base
        },
        TrimSpec {
            turn_rate_radps: 0.45,
            ..base
        },
    ];
    for s in bad {
        let r = std::panic::catch_unwind(|| trim(&model, &s));
        let r = r.unwrap_or_else(|_| panic!("panicked on {s:?}"));
        let e = r.expect_err(&format!("{s:?} should not trim"));
        println!("{s:?} -> {e}");
        assert!(!e.to_string().is_empty());
    }
    // The impossible climb names the cause.
    let e = trim(
        &model,
        &TrimSpec {
            vertical: Vertical::Gamma(0.3),
            ..base
        },
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            Error::TrimImpossible {
                limit: beaver_mc::error::TrimLimit::TakeOffRating { .. }
            }
        ) && e.to_string().contains("engine"),
        "{e}"
    );
}

#[test]
fn prop_out_of_validity_speed_trims_with_warning() {
    let t = trim(
        &Beaver::fdc(),
        &TrimSpec {
            v_mps: 32.0,
            ..TrimSpec::default()
        },
    )
    .unwrap();
    assert!(
        t.warnings.iter().any(|w| w.contains("validity")),
        "{:?}",
        t.warnings
    );
    let t = trim(&Beaver::fdc(), &TrimSpec::default()).unwrap();
    assert!(t.warnings.is_empty());
}
