//! fdc_val_*: the model against FDC 1.3.3's own stored numbers.

use crate::common::*;
use beaver_mc::model::Beaver;

#[test]
fn fdc_val_derivatives_at_all_tri_points() {
    let data = fdc();
    let model = Beaver::fdc();
    let mut worst = 0.0f64;
    for (name, e) in data["tri"].as_object().unwrap() {
        let x = vec12(&e["x"]);
        let u = fdc_u(e);
        let want = vec12(&e["xdot"]);
        let got = model.derivatives(&x, &u);
        for i in 0..12 {
            let scale = want[i].abs().max(1e-3);
            let rel = (got[i] - want[i]).abs() / scale;
            worst = worst.max(rel);
            println!(
                "{name} row {i}: got {:.17e} want {:.17e} rel {rel:.2e}",
                got[i], want[i]
            );
            assert!(
                rel <= 1e-9,
                "{name}, row {i}: got {} want {} (rel {rel:e})",
                got[i],
                want[i]
            );
        }
    }
    println!("worst relative deviation {worst:e}");
}

use beaver_mc::linearize::{linearize, LAT_STATES, LONG_STATES};
use beaver_mc::trim::{trim, TrimSpec, Vertical, TRIM_TOLERANCE};

fn spec(h_m: f64, vertical: Vertical) -> TrimSpec {
    TrimSpec {
        v_mps: 45.0,
        h_m,
        vertical,
        ..TrimSpec::default()
    }
}

/// docs/design/model.md §8 "reference root" rows: [α, β, θ, δe, δa, δr, pz, γ]. Regression
/// values, not an independent oracle: they are cited as the roots of a reference
/// implementation of which no file or script is in the repository (issue 37). What makes
/// them roots is checked independently — the trim residual ≤ 1e-10 of f(x, u), whose
/// every term is validated against FDC's own dx/dt (`fdc_val_` tests) — and these
/// pinned values then catch a change of the root found (another branch, a changed
/// constant) to the printed digits.
const CR4520_OURS: [f64; 8] = [
    0.12602600, -0.0137128, 0.12602600, -0.0289943, 0.00929037, -0.0441556, 22.657375, 0.0,
];
const CR4560_OURS: [f64; 8] = [
    0.14438806, -0.0147127, 0.14438806, -0.0425216, 0.00914113, -0.0459709, 21.071589, 0.0,
];
const CR4520_PZ20_OURS: [f64; 8] = [
    0.12929276, -0.0131927, 0.11273691, -0.0263725, 0.00932253, -0.0415630, 20.0, -0.01655,
];

fn check_trim(h_m: f64, vertical: Vertical, want: [f64; 8]) {
    let t = trim(&Beaver::fdc(), &spec(h_m, vertical)).unwrap();
    let got = [
        t.x.alpha_rad,
        t.x.beta_rad,
        t.x.theta_rad,
        t.u.de_rad,
        t.u.da_rad,
        t.u.dr_rad,
        t.u.pz_inhg,
        t.gamma_rad,
    ];
    println!(
        "trim {vertical:?} H={h_m}: {got:?} residual {:e} in {} iterations",
        t.residual, t.iterations
    );
    assert!(t.residual <= TRIM_TOLERANCE);
    for k in 0..8 {
        // docs/design/model.md prints 6-8 significant figures: compare to 1e-6 (last printed digit ±1
        // of the 8-digit entries; pz to 1e-6 relative).
        let tol = if k == 6 {
            1e-6 * want[k].abs() + 5e-7
        } else if k == 7 {
            5e-6
        } else {
            1e-6
        };
        assert!(
            (got[k] - want[k]).abs() <= tol,
            "element {k}: got {} want {}",
            got[k],
            want[k]
        );
    }
}

#[test]
fn regress_trim_cr4520_level_exact_root() {
    check_trim(609.6, Vertical::Gamma(0.0), CR4520_OURS);
}

#[test]
fn regress_trim_cr4560_level_exact_root() {
    check_trim(1828.8, Vertical::Gamma(0.0), CR4560_OURS);
}

#[test]
fn regress_trim_cr4520_pz20_exact_root() {
    check_trim(609.6, Vertical::Pz(20.0), CR4520_PZ20_OURS);
}

/// FDC's own (FMINS) .lin trims lie within their simplex tolerance of our exact root:
/// docs/design/model.md §8 quotes |Δα| = 1.7e-6, |Δβ| = 7.2e-6, |Δδ| ≤ 4e-6, ΔPz = −1.2e-4 inHg.
#[test]
fn fdc_val_trim_fdc_lin_points_within_fmins_tolerance() {
    let data = fdc();
    for (name, h) in [("cr4520.lin", 609.6), ("cr4560.lin", 1828.8)] {
        let e = &data["lin"][name];
        let x = vec12(&e["x"]);
        let u = fdc_u(e);
        let t = trim(&Beaver::fdc(), &spec(h, Vertical::Gamma(0.0))).unwrap();
        let ours_x = t.x.to_vector();
        let ours_u = t.u.to_vector();
        for i in [1, 2, 7] {
            assert!((ours_x[i] - x[i]).abs() < 1e-5, "{name} x[{i}]");
        }
        for i in 0..3 {
            assert!((ours_u[i] - u[i]).abs() < 1e-5, "{name} u[{i}]");
        }
        assert!((ours_u[5] - u[5]).abs() < 2e-4, "{name} pz");
        // And FDC's point is not an exact equilibrium of the same model (residual ~1e-6).
        let r = Beaver::fdc().derivatives(&x, &u);
        let res = (0..6).map(|i| r[i].abs()).fold(0.0, f64::max);
        println!("{name}: FDC point residual {res:e}");
        assert!(res > 1e-8 && res < 1e-4);
    }
}

/// LINMOD forward differences with δ_j = 1e-5·(1 + 1e-3|x_j|) carry a truncation error
/// ≈ ½ f''_jj δ_j (docs/design/model.md §9: ∂ẋe/∂α = −2.25e-4 = −½·45·1e-5). The bound per element is
/// that term (from our own second differences) with 10 % margin, plus FDC round-off
/// ε|f|/δ; nothing is tuned.
#[test]
fn fdc_val_linear_model_matches_aclin_within_linmod_truncation() {
    let data = fdc();
    let model = Beaver::fdc();
    for name in ["cr4520.lin", "cr4560.lin", "dhc2lins.lin"] {
        let e = &data["lin"][name];
        let x = vec12(&e["x"]);
        let u = fdc_u(e);
        let lin = linearize(&model, &x, &u);
        let (a_fdc, b_fdc) = (mat12(&e["A"]), mat12(&e["B"]));
        let f0 = model.derivatives(&x, &u);
        let mut worst_a = 0.0f64;
        for (mat, fdc_m, is_b) in [(&lin.a, &a_fdc, false), (&lin.b, &b_fdc, true)] {
            for j in 0..12 {
                let v0 = if is_b { u[j] } else { x[j] };
                let delta = 1e-5 * (1.0 + 1e-3 * v0.abs());
                let h2 = 1e-4 * v0.abs().max(1.0);
                let f = |d: f64| {
                    let (mut xx, mut uu) = (x, u);
                    if is_b {
                        uu[j] += d
                    } else {
                        xx[j] += d
                    }
                    model.derivatives(&xx, &uu)
                };
                let second = (f(h2) - 2.0 * f0 + f(-h2)) / (h2 * h2);
                for i in 0..12 {
                    // Round-off of a forward difference: ε·M_i/δ_j with M_i the size of the
                    // terms summed in row i (|f_i| + Σ_k |A_ik||x_k|, e.g. V for the xyHdot rows).
                    let m_i = f0[i].abs()
                        + (0..12)
                            .map(|k| lin.a[(i, k)].abs() * x[k].abs())
                            .sum::<f64>()
                        + 1.0;
                    let bound = 0.55 * second[i].abs() * delta + 4.0 * f64::EPSILON * m_i / delta;
                    let dev = (mat[(i, j)] - fdc_m[(i, j)]).abs();
                    if !is_b {
                        worst_a = worst_a.max(dev);
                    }
                    assert!(
                        dev <= bound,
                        "{name} {}[{i},{j}]: ours {} FDC {} dev {dev:e} > bound {bound:e}",
                        if is_b { "B" } else { "A" },
                        mat[(i, j)],
                        fdc_m[(i, j)]
                    );
                }
            }
        }
        println!("{name}: max |A - A_fdc| = {worst_a:e}");
    }
}

/// docs/design/model.md §9 mode table (FDC cr4520.lin / cr4560.lin), 4 significant figures.
#[test]
fn fdc_val_modes_match_aclin_tables() {
    let cases = [
        (
            609.6,
            [
                (-2.43874, 2.44100),
                (-0.01647, 0.25605),
                (-0.53721, 1.00809),
                (-5.79237, 0.0),
                (-0.04924, 0.0),
            ],
            [
                (3.4505, 0.7068, 2.574),
                (0.2566, 0.0642, 24.54),
                (1.1423, 0.4703, 6.233),
            ],
            [0.1726, 20.31],
        ),
        (
            1828.8,
            [
                (-2.16060, 2.41116),
                (-0.01614, 0.26307),
                (-0.47634, 0.96920),
                (-5.13413, 0.0),
                (-0.04575, 0.0),
            ],
            [
                (3.2376, 0.6674, 2.606),
                (0.2636, 0.0612, 23.88),
                (1.0799, 0.4411, 6.483),
            ],
            [0.1948, 21.86],
        ),
    ];
    // Agreement to the printed precision, at most 4 significant figures: half a unit
    // of the last compared digit.
    let sig4 = |a: f64, b: f64| {
        let printed_sf = format!("{}", b.abs())
            .trim_start_matches(['0', '.'])
            .replace('.', "")
            .len() as i32;
        let sf = printed_sf.min(4);
        let unit = 10f64.powi(b.abs().log10().floor() as i32 - sf + 1);
        (a - b).abs() <= 0.5 * unit * (1.0 + 1e-9)
    };
    for (h, eig, osc, tau) in cases {
        let t = trim(&Beaver::fdc(), &spec(h, Vertical::Gamma(0.0))).unwrap();
        let lin = linearize(&Beaver::fdc(), &t.x.to_vector(), &t.u.to_vector());
        let modes = lin.modes();
        let names = ["short_period", "phugoid", "dutch_roll", "roll", "spiral"];
        for (k, n) in names.iter().enumerate() {
            let m = modes
                .iter()
                .find(|m| m.name == *n)
                .unwrap_or_else(|| panic!("mode {n} missing: {modes:?}"));
            println!("H={h} {n}: {:?}", m);
            assert!(
                sig4(m.eigenvalue[0], eig[k].0),
                "{n} re {} vs {}",
                m.eigenvalue[0],
                eig[k].0
            );
            if eig[k].1 != 0.0 {
                assert!(sig4(m.eigenvalue[1], eig[k].1), "{n} im");
                let (wn, z, p) = osc[k];
                assert!(
                    sig4(m.wn.unwrap(), wn)
                        && sig4(m.zeta.unwrap(), z)
                        && sig4(m.period.unwrap(), p),
                    "{n}: {m:?}"
                );
            } else {
                assert!(sig4(m.time_constant.unwrap(), tau[k - 3]), "{n} tau");
            }
        }
        // Block sanity: the 4x4 blocks are taken from the full A.
        assert_eq!(lin.a_block(&LONG_STATES)[(0, 1)], lin.a[(0, 1)]);
        assert_eq!(lin.a_block(&LAT_STATES)[(1, 0)], lin.a[(3, 2)]);
    }
}

/// docs/design/model.md §9: full 12-state eigenvalues at CR4520 include a slightly unstable
/// altitude/density root +2.38e-4 and three zeros (ψ, xe, ye).
#[test]
fn fdc_val_full_coupled_eigenvalues_cr4520() {
    let t = trim(&Beaver::fdc(), &spec(609.6, Vertical::Gamma(0.0))).unwrap();
    let lin = linearize(&Beaver::fdc(), &t.x.to_vector(), &t.u.to_vector());
    let e = lin.full_eigenvalues();
    println!("{e:?}");
    let want = [
        (-5.79172, 0.0),
        (-2.43555, 2.45279),
        (-0.54072, 1.00428),
        (-0.04675, 0.0),
        (-0.01784, 0.25799),
    ];
    for (re, im) in want {
        assert!(
            e.iter().any(|l| (l.re - re).abs() <= 5e-4 * re.abs()
                && (l.im.abs() - im).abs() <= 5e-4 * im.max(1e-3)),
            "missing {re} {im}"
        );
    }
    let unstable: Vec<_> = e.iter().filter(|l| l.re > 1e-6).collect();
    assert_eq!(unstable.len(), 1);
    assert!(
        (unstable[0].re - 2.38e-4).abs() < 0.01e-4,
        "{:?}",
        unstable[0]
    );
    // ψ, xe, ye give a defective zero block: computed eigenvalues scatter by √(ε‖A‖) ≈ 1e-7.
    let zero_tol = (f64::EPSILON * lin.a.norm()).sqrt() * 10.0;
    assert_eq!(e.iter().filter(|l| l.norm() < zero_tol).count(), 3);
}
