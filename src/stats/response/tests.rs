//! Unit tests of the Dryden response model.

use super::*;
use nalgebra::SMatrix;

/// The Dryden system of a model.
pub(super) fn dryden(m: &ResponseModel) -> &Augmented<NA, { NA + NN }> {
    match m {
        ResponseModel::Dryden(a) => a,
        ResponseModel::VonKarman(_) => panic!("a Dryden model"),
    }
}
use crate::model::Beaver;
use crate::trim::{trim, TrimSpec};
use crate::turbulence::spectra::{psd_per_hz, sampled_autocovariance, SampledModel};
use crate::turbulence::Axis;
use crate::welch::WelchConfig;

fn model() -> (ResponseModel, f64) {
    let b = Beaver::default();
    let t = trim(&b, &TrimSpec::default()).unwrap();
    let (x, u) = (t.x.to_vector(), t.u.to_vector());
    let lin = crate::linearize::linearize(&b, &x, &u);
    (
        ResponseModel::new(&lin, &DrydenParams::OLOOP2, x[ix::V], FixedStates::NONE),
        x[ix::V],
    )
}

/// The gust rows of the augmented model reproduce the Dryden spectra (continuous)
/// and the stationary expected Welch estimate of the ZOH-sampled filters.
#[test]
fn gust_rows_reproduce_the_dryden_theory() {
    let (m, v) = model();
    for (a, ch) in crate::sim::GUST_CHANNELS.iter().enumerate() {
        for f in [0.01, 0.1, 1.0, 5.0] {
            let got = m.continuous_psd(ch, f).unwrap();
            let want = psd_per_hz(&DrydenParams::OLOOP2, Axis::ALL[a], f, v);
            assert!(
                (got / want - 1.0).abs() < 1e-10,
                "{ch} {f}: {got} vs {want}"
            );
        }
    }
    let cfg = WelchConfig::half_overlap(128);
    let mut w = Welch::new(cfg).unwrap();
    let (dt, mstep, n) = (0.01, 2, 640);
    let e = m
        .expected_welch(&["ug_mps", "wg_mps"], dt, mstep, 0, n, true, &mut w)
        .unwrap();
    for (c, a) in [(0usize, Axis::U), (1, Axis::W)] {
        let r: Vec<f64> = sampled_autocovariance(
            &DrydenParams::OLOOP2,
            a,
            v,
            dt,
            SampledModel::Zoh,
            128 * mstep,
        )
        .into_iter()
        .step_by(mstep)
        .collect();
        let want = w.expected(&r, 1.0 / (dt * mstep as f64)).unwrap();
        // The engine starts the filters from the continuous P∞, the ZOH process's
        // own stationary covariance differs by O((h/τ)²) ≈ 1e-5.
        for (j, (g, wv)) in e[c].iter().zip(&want).enumerate() {
            assert!((g / wv - 1.0).abs() < 1e-4, "{a:?} bin {j}: {g} vs {wv}");
        }
    }
}

/// theory_val: the rotational rows of the augmented model are the filters of
/// `turbulence::rotational` (themselves tied to MIL-F-8785C's Φp, Φq, Φr): the
/// continuous PSD of each rotational state equals the standard's spectrum to 1e-9,
/// and the filter block of `p_filter` (with the rotational states' cross terms) is
/// the stationary covariance, F P + P Fᵀ + G Gᵀ = 0 there. Without rotational gusts
/// those states are decoupled and undriven. Defects tried: the q lag's sign of ẇ/V
/// flipped (no PSD change — the covariance cross terms then fail), kn left out of the
/// lag rows (the PSDs fail).
#[test]
fn theory_val_rotational_rows_are_their_filters() {
    use crate::turbulence::rotational::{psd_per_hz, RotAxis};
    let b = Beaver::default();
    let t = trim(&b, &TrimSpec::default()).unwrap();
    let (x, u) = (t.x.to_vector(), t.u.to_vector());
    let lin = crate::linearize::linearize(&b, &x, &u);
    let p = DrydenParams::OLOOP2;
    let v = x[ix::V];
    let model = ResponseModel::with_rotational_gusts(&lin, &p, v, FixedStates::NONE);
    let m = dryden(&model);
    let state_psd = |k: usize, f: f64| {
        let w = 2.0 * std::f64::consts::PI * f;
        let a = SMatrix::<Complex<f64>, NA, NA>::from_fn(|i, j| {
            let d = if i == j {
                Complex::new(0.0, w)
            } else {
                Complex::new(0.0, 0.0)
            };
            d - Complex::new(m.f[(i, j)], 0.0)
        });
        let x = a.lu().solve(&m.g.map(|x| Complex::new(x, 0.0))).unwrap();
        2.0 * (0..NN).map(|n| x[(k, n)].norm_sqr()).sum::<f64>()
    };
    for rot in RotAxis::ALL {
        for f in [0.02, 0.2, 1.0, 5.0] {
            let got = state_psd(ROT + rot.index(), f);
            let want = psd_per_hz(&p, Spectrum::Dryden, rot, f, v, crate::model::params::B_M);
            assert!((got / want - 1.0).abs() < 1e-9, "{rot:?} {f}: {got} {want}");
        }
    }
    let res = m.f * m.p_start + m.p_start * m.f.transpose() + m.g * m.g.transpose();
    let scale = m.p_start.amax();
    for i in 8..NA {
        for j in 8..NA {
            assert!(
                res[(i, j)].abs() < 1e-9 * scale.max(1.0),
                "({i}, {j}): {}",
                res[(i, j)]
            );
        }
    }
    assert!(
        m.p_start[(ROT + 1, 11)] != 0.0,
        "q_g correlates with the w filter"
    );
    let plain = ResponseModel::new(&lin, &p, v, FixedStates::NONE);
    let plain = dryden(&plain);
    for j in 0..3 {
        assert!((0..NN).all(|n| plain.g[(ROT + j, n)] == 0.0));
        assert!((0..NA).all(|k| k == ROT + j || plain.f[(ROT + j, k)] == 0.0));
        assert!((0..8).all(|r| plain.f[(r, ROT + j)] == 0.0));
    }
}

/// The response channel names are the model's state names of RESPONSE_STATES (the
/// rows of H follow that order), then nz.
#[test]
fn channel_names_follow_the_kept_states() {
    for (k, &xi) in RESPONSE_STATES.iter().enumerate() {
        assert_eq!(THEORY_CHANNELS[3 + k], crate::model::STATE_NAMES[xi]);
    }
    assert_eq!(THEORY_CHANNELS[11], "nz_g");
}

/// Fixed states are held: their rows carry only −1 on the diagonal (no coupling, no
/// noise), every channel is reached without fixed states, and q fixed at a
/// wings-level trim cuts θ off (θ̇ = q cos φ − r sin φ) but not α; the continuous
/// PSD of the fixed channel is zero.
#[test]
fn fixed_states_are_held_and_cut_channels_off() {
    let b = Beaver::default();
    let t = trim(&b, &TrimSpec::default()).unwrap();
    let (x, u) = (t.x.to_vector(), t.u.to_vector());
    let lin = crate::linearize::linearize(&b, &x, &u);
    let free = ResponseModel::new(&lin, &DrydenParams::OLOOP2, x[ix::V], FixedStates::NONE);
    assert!(THEORY_CHANNELS
        .iter()
        .all(|c| free.reaches(c) == Some(true)));
    let q = FixedStates::from_indices(&[ix::Q]);
    let model = ResponseModel::new(&lin, &DrydenParams::OLOOP2, x[ix::V], q);
    let m = dryden(&model);
    let r = RESPONSE_STATES.iter().position(|&s| s == ix::Q).unwrap();
    assert_eq!(m.f[(r, r)], -1.0);
    assert!((0..NA).all(|j| j == r || m.f[(r, j)] == 0.0));
    assert!((0..3).all(|k| m.g[(r, k)] == 0.0));
    assert_eq!(model.reaches("theta_rad"), Some(false));
    assert_eq!(model.reaches("alpha_rad"), Some(true));
    for f in [0.01, 0.3] {
        assert_eq!(model.continuous_psd("q_radps", f), Some(0.0));
        assert!(model.continuous_psd("alpha_rad", f).unwrap() > 0.0);
    }
}

/// The 8-state reduction keeps the aircraft's stable modes; the filters add their
/// poles −V/L (u, once) and −V/L (v, w, double).
#[test]
fn augmented_model_is_stable() {
    let (m, v) = model();
    let ev = m.eigenvalues();
    assert_eq!(ev.len(), NA);
    assert!(ev.iter().all(|l| l.re < 0.0), "{ev:?}");
    let pole = -v / 150.0;
    let n_filter = ev.iter().filter(|l| (l.re - pole).abs() < 1e-5).count();
    assert_eq!(n_filter, 5, "{ev:?}");
}
