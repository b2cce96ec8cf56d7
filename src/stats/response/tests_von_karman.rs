//! Unit tests of the von Kármán response model against the modal filters' own theory
//! ([`crate::turbulence::von_karman::ModalFilter`], [`crate::turbulence::rotational`]).

use super::build::VK_OFFSETS;
use super::*;
use crate::model::state::iu;
use crate::model::Beaver;
use crate::trim::{trim, TrimSpec};
use crate::turbulence::rotational::{self, RotAxis};
use crate::turbulence::spectra::SampledModel;
use crate::turbulence::von_karman::ModalFilter;
use crate::turbulence::Axis;
use crate::welch::WelchConfig;
use nalgebra::{SMatrix, SVector};

type Vk = Augmented<NA_VK, { NA_VK + NN }>;

fn vk(m: &ResponseModel) -> &Vk {
    match m {
        ResponseModel::VonKarman(a) => a,
        ResponseModel::Dryden(_) => panic!("a von Kármán model"),
    }
}

/// The trim of CR4520, its linearisation and the airspeed.
fn linear() -> (LinearModel, f64) {
    let b = Beaver::default();
    let t = trim(&b, &TrimSpec::default()).unwrap();
    let (x, u) = (t.x.to_vector(), t.u.to_vector());
    (crate::linearize::linearize(&b, &x, &u), x[ix::V])
}

const DT: f64 = 0.01;

/// theory_val: the gust rows of the von Kármán model are the modal filters as the
/// engine runs them. (1) Continuous PSD of u_g, v_g, w_g against
/// `ModalFilter::psd_per_hz` at 0.01–20 Hz (1e-10: the same partial fractions in
/// another form). (2) The start covariance: each axis block is
/// `ModalFilter::stationary_zoh(noise_dt)` bit for bit, and the filter block of the
/// start is stationary under the model's own ZOH discretisation (P = Φ P Φᵀ + Q on
/// the filter and rotational states, 1e-9 of max|P|). (3) The expected Welch estimate
/// of the gusts from that start equals the Welch expectation of the filter's own
/// ZOH-sampled autocovariance (`ModalFilter::sampled_autocovariance`, 1e-9), and the
/// variance c P cᵀ its R[0]. (4) The rate feed-through: the noise column of every
/// aircraft row is Σ_axes B_ẇ,a · Σ_i c_i ω_i (the −c_i ω_i n of ġ), and each
/// aircraft channel's continuous PSD equals an independent composition — the 8-state
/// (jωI − A)⁻¹ [B_w + jω B_ẇ] H_a(jω) per axis with H_a the modal filter's
/// `response` (ġ = jω g in the frequency domain; 1e-8).
///
/// Defects tried (each fails it): the noise feed-through Σ c_i ω_i dropped from ġ
/// (part 4, the noise column); the Dryden filters in the von Kármán model (part 1, u_g
/// at 0.01 Hz 12.77 against 12.54); the start from `stationary_continuous` instead of
/// `stationary_zoh` (part 2).
#[test]
fn theory_val_von_karman_rows_are_the_modal_filters() {
    let (lin, v) = linear();
    let p = DrydenParams::OLOOP2;
    let model = ResponseModel::von_karman(&lin, &p, v, FixedStates::NONE, false, DT);
    let m = vk(&model);
    assert_eq!(model.states(), NA_VK);
    let filters = Axis::ALL.map(|a| ModalFilter::new(&p, a, v));
    // (1) PSD of the gust rows.
    for (a, ch) in crate::sim::GUST_CHANNELS.iter().enumerate() {
        for f in [0.01, 0.1, 1.0, 5.0, 20.0] {
            let got = model.continuous_psd(ch, f).unwrap();
            let want = filters[a].psd_per_hz(f);
            assert!(
                (got / want - 1.0).abs() < 1e-10,
                "{ch} {f}: {got} vs {want}"
            );
        }
    }
    // (2) The start: the engine's ZOH covariance per axis, stationary under the model.
    for (a, f) in filters.iter().enumerate() {
        let pz = f.stationary_zoh(DT);
        let o = VK_OFFSETS[a];
        for i in 0..f.n {
            for j in 0..f.n {
                assert_eq!(m.p_start[(o + i, o + j)], pz[(i, j)], "axis {a} ({i}, {j})");
            }
        }
    }
    let (phi, q) = m.zoh(DT);
    let next = phi * m.p_start * phi.transpose() + q;
    let scale = m.p_start.amax();
    for i in 8..NA_VK - 3 {
        for j in 8..NA_VK - 3 {
            let d = (next[(i, j)] - m.p_start[(i, j)]).abs();
            assert!(d < 1e-9 * scale, "({i}, {j}): {d} of {scale}");
        }
    }
    // (3) Expected Welch of the gusts against the filters' own ZOH theory.
    let cfg = WelchConfig::half_overlap(128);
    let mut w = Welch::new(cfg).unwrap();
    let (mstep, n) = (2, 640);
    let e = model
        .expected_welch(
            &["ug_mps", "vg_mps", "wg_mps"],
            DT,
            mstep,
            0,
            n,
            true,
            &mut w,
        )
        .unwrap();
    for (a, f) in filters.iter().enumerate() {
        let r: Vec<f64> = f
            .sampled_autocovariance(DT, SampledModel::Zoh, 128 * mstep)
            .into_iter()
            .step_by(mstep)
            .collect();
        let c: SVector<f64, NA_VK> = m.h.row(a).transpose();
        let var = (c.transpose() * m.p_start * c)[(0, 0)];
        assert!(
            (var / r[0] - 1.0).abs() < 1e-12,
            "axis {a}: {var} vs {}",
            r[0]
        );
        let want = w.expected(&r, 1.0 / (DT * mstep as f64)).unwrap();
        for (j, (g, wv)) in e[a].iter().zip(&want).enumerate() {
            assert!((g / wv - 1.0).abs() < 1e-9, "axis {a} bin {j}: {g} vs {wv}");
        }
    }
    // (4) The rate feed-through, in G and in the composed frequency response.
    let kn: [f64; 3] = std::array::from_fn(|a| {
        (0..filters[a].n)
            .map(|i| filters[a].c[i] * filters[a].omega[i])
            .sum()
    });
    for (r, &xi) in RESPONSE_STATES.iter().enumerate() {
        for (a, k) in kn.iter().enumerate() {
            let want = lin.b[(xi, iu::UWDOT + a)] * k;
            assert_eq!(m.g[(r, a)], want, "row {r} noise {a}");
        }
    }
    composed_psd_check(&model, &lin, &filters);
}

/// Part (4) of the test above: each aircraft channel's PSD against the 8-state
/// aircraft transfer function composed with the modal filters' frequency responses.
fn composed_psd_check(model: &ResponseModel, lin: &LinearModel, filters: &[ModalFilter; 3]) {
    let nz = crate::linearize::OUTPUT_NAMES
        .iter()
        .position(|n| *n == "nz_g")
        .unwrap();
    for f in [0.02, 0.2, 1.0, 3.0, 10.0] {
        let w = 2.0 * std::f64::consts::PI * f;
        let a8 = SMatrix::<Complex<f64>, 8, 8>::from_fn(|i, j| {
            let d = if i == j {
                Complex::new(0.0, w)
            } else {
                0.0.into()
            };
            d - Complex::new(lin.a[(RESPONSE_STATES[i], RESPONSE_STATES[j])], 0.0)
        });
        let lu = a8.lu();
        let mut psd = [0.0f64; 9];
        for (a, filt) in filters.iter().enumerate() {
            let ha = filt.response(w);
            let u = SVector::<Complex<f64>, 8>::from_fn(|i, _| {
                let xi = RESPONSE_STATES[i];
                (Complex::new(lin.b[(xi, iu::UW + a)], 0.0)
                    + Complex::new(0.0, w) * lin.b[(xi, iu::UWDOT + a)])
                    * ha
            });
            let x = lu.solve(&u).unwrap();
            for (k, pk) in psd.iter_mut().enumerate().take(8) {
                *pk += 2.0 * x[k].norm_sqr();
            }
            let y: Complex<f64> = (0..8).map(|j| x[j] * lin.c[(nz, RESPONSE_STATES[j])]).sum();
            psd[8] += 2.0 * y.norm_sqr();
        }
        for (k, ch) in THEORY_CHANNELS[3..].iter().enumerate() {
            let got = model.continuous_psd(ch, f).unwrap();
            assert!(
                (got / psd[k] - 1.0).abs() < 1e-8,
                "{ch} {f} Hz: {got} vs composed {}",
                psd[k]
            );
        }
    }
}

/// theory_val: with rotational gusts the von Kármán model's q_g, r_g (and p_g) states
/// are the filters of `rotational::state_space(.., VonKarman, ..)`: their continuous
/// PSDs equal the state-space filters' (1e-9; those are tied to MIL-F-8785C's Φq, Φr
/// within the fit by `turbulence::rotational`'s tests); the start reproduces the
/// engine's conditional draw — the covariance of [ξ_w; q_g] (and [ξ_v; r_g]) equals the
/// augmented filter's ZOH stationary covariance (1e-9 of its largest entry, the
/// pseudo-inverse's truncation aside), and that start is stationary under the model's
/// own ZOH discretisation (1e-9 of max|P|); without rotational gusts those states stay
/// decoupled and undriven. Defects tried (each fails it): the noise feed-through dropped
/// from ġ altogether, or from the lag rows only (the q PSD: 7.0e-3 against 5.8e-5 at
/// 0.02 Hz); the sign of the r lag flipped in F (the PSDs pass,
/// the stationarity of the start fails, 9.5e-5 against 9.6e-8); the start from the
/// continuous stationary covariance (the [ξ_w; q_g] block, 3.4e-7 against 9.6e-8).
#[test]
fn theory_val_von_karman_rotational_rows_are_their_filters() {
    let (lin, v) = linear();
    let p = DrydenParams::OLOOP2;
    let model = ResponseModel::von_karman(&lin, &p, v, FixedStates::NONE, true, DT);
    let m = vk(&model);
    let state_psd = |k: usize, f: f64| {
        let x = m.frequency_response(f).unwrap();
        2.0 * (0..NN).map(|n| x[(k, n)].norm_sqr()).sum::<f64>()
    };
    let b = crate::model::params::B_M;
    for rot in RotAxis::ALL {
        let ss = rotational::state_space(&p, Spectrum::VonKarman, rot, v, b);
        for f in [0.02, 0.2, 1.0, 5.0] {
            let got = state_psd(ROT_VK + rot.index(), f);
            let want = ss.psd_per_hz(f);
            assert!((got / want - 1.0).abs() < 1e-9, "{rot:?} {f}: {got} {want}");
        }
        let cov = ss.stationary_zoh(DT);
        let me = ROT_VK + rot.index();
        let (axis, n) = match rot {
            RotAxis::P => (None, 0),
            RotAxis::Q => (Some(2), cov.nrows() - 1),
            RotAxis::R => (Some(1), cov.nrows() - 1),
        };
        let scale = cov.amax();
        let idx = |j: usize| match axis {
            Some(a) if j < n => VK_OFFSETS[a] + j,
            _ => me,
        };
        for i in 0..=n {
            for j in 0..=n {
                let d = (m.p_start[(idx(i), idx(j))] - cov[(i, j)]).abs();
                assert!(d < 1e-9 * scale, "{rot:?} ({i}, {j}): {d} of {scale}");
            }
        }
    }
    // The start is stationary under the model's own ZOH on every filter and rotational
    // state (ties the rows of F to the engine's covariance: a sign of a lag leaves the
    // PSDs alone, not this).
    let (phi, q) = m.zoh(DT);
    let next = phi * m.p_start * phi.transpose() + q;
    let scale = m.p_start.amax();
    for i in 8..NA_VK {
        for j in 8..NA_VK {
            let d = (next[(i, j)] - m.p_start[(i, j)]).abs();
            assert!(d < 1e-9 * scale, "stationary ({i}, {j}): {d} of {scale}");
        }
    }
    let plain = ResponseModel::von_karman(&lin, &p, v, FixedStates::NONE, false, DT);
    let plain = vk(&plain);
    for j in 0..3 {
        let r = ROT_VK + j;
        assert!((0..NN).all(|n| plain.g[(r, n)] == 0.0));
        assert!((0..NA_VK).all(|k| k == r || plain.f[(r, k)] == 0.0));
        assert!((0..8).all(|a| plain.f[(a, r)] == 0.0));
        assert!((0..NA_VK).all(|k| plain.p_start[(r, k)] == 0.0));
    }
}

/// The von Kármán model is stable (the aircraft's modes, the filters' real poles −ω_i,
/// the lags), every channel is reached, and `for_spectrum` picks each model.
#[test]
fn von_karman_model_is_stable_and_reaches_every_channel() {
    let (lin, v) = linear();
    let p = DrydenParams::OLOOP2;
    let m = ResponseModel::for_spectrum(
        Spectrum::VonKarman,
        &lin,
        &p,
        v,
        FixedStates::NONE,
        true,
        DT,
    );
    assert!(matches!(m, ResponseModel::VonKarman(_)));
    let ev = m.eigenvalues();
    assert_eq!(ev.len(), NA_VK);
    assert!(ev.iter().all(|l| l.re < 0.0), "{ev:?}");
    let fastest = ModalFilter::new(&p, Axis::W, v).omega[5];
    assert!(ev.iter().any(|l| (l.re + fastest).abs() < 1e-6 * fastest));
    assert!(THEORY_CHANNELS.iter().all(|c| m.reaches(c) == Some(true)));
    let d = ResponseModel::for_spectrum(Spectrum::Dryden, &lin, &p, v, FixedStates::NONE, true, DT);
    assert!(matches!(d, ResponseModel::Dryden(_)));
    assert_eq!(d.states(), NA);
}
