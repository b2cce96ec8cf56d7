//! Assembling F, G, H and the start covariance of a response model: the turbulence
//! filters of the cell's spectrum (Dryden or von Kármán), the rotational gusts, the
//! aircraft rows, the held states (module [`super`]).

use super::augmented::Augmented;
use super::{NN, RESPONSE_STATES};
use crate::fixed::FixedStates;
use crate::linearize::LinearModel;
use crate::model::params::B_M;
use crate::model::state::iu;
use crate::turbulence::dryden::{coeffs_u, coeffs_vw, stationary_u, stationary_vw};
use crate::turbulence::rotational::{self, RotAxis, RotCoeffs};
use crate::turbulence::von_karman::ModalFilter;
use crate::turbulence::{Axis, DrydenParams, Spectrum};
use nalgebra::SMatrix;

/// The gusts as functions of the state and the noise: g = Cg z, ġ = Kx z + Kn n.
pub(super) struct GustRows<const N: usize> {
    cg: SMatrix<f64, 3, N>,
    kx: SMatrix<f64, 3, N>,
    kn: SMatrix<f64, 3, NN>,
}

/// First state of each axis' von Kármán filter: u 5 states, v and w 6 each.
pub(super) const VK_OFFSETS: [usize; 3] = [8, 13, 19];

/// The Dryden filters at z[8..13] (constant coefficients at `v_mps`): u ẋ = n − a x,
/// g = b0 x; v, w ẋ1 = x2, ẋ2 = n − a0 x1 − a1 x2, g = b0 x1 + b1 x2.
pub(super) fn dryden_filters<const N: usize, const M: usize>(
    m: &mut Augmented<N, M>,
    params: &DrydenParams,
    v_mps: f64,
) -> GustRows<N> {
    let s = params.sigma();
    let l = params.length();
    let cu = coeffs_u(s[0], l[0], v_mps);
    let cv = coeffs_vw(s[1], l[1], v_mps);
    let cw = coeffs_vw(s[2], l[2], v_mps);
    let mut r = GustRows {
        cg: SMatrix::zeros(),
        kx: SMatrix::zeros(),
        kn: SMatrix::zeros(),
    };
    let (f, g) = (&mut m.f, &mut m.g);
    f[(8, 8)] = -cu.a0;
    g[(8, 0)] = 1.0;
    r.cg[(0, 8)] = cu.b0;
    r.kx[(0, 8)] = -cu.b0 * cu.a0;
    r.kn[(0, 0)] = cu.b0;
    for (a, c, i) in [(1usize, cv, 9usize), (2, cw, 11)] {
        f[(i, i + 1)] = 1.0;
        f[(i + 1, i)] = -c.a0;
        f[(i + 1, i + 1)] = -c.a1;
        g[(i + 1, a)] = 1.0;
        r.cg[(a, i)] = c.b0;
        r.cg[(a, i + 1)] = c.b1;
        r.kx[(a, i)] = -c.b1 * c.a0;
        r.kx[(a, i + 1)] = c.b0 - c.b1 * c.a1;
        r.kn[(a, a)] = c.b1;
    }
    r
}

/// The von Kármán modal filters at [`VK_OFFSETS`] ([`ModalFilter`] at `v_mps`):
/// ξ̇_i = ω_i (n − ξ_i), g = Σ c_i ξ_i, so ġ = −Σ c_i ω_i ξ_i + (Σ c_i ω_i) n — the
/// noise feeds the gust rate directly.
pub(super) fn von_karman_filters<const N: usize, const M: usize>(
    m: &mut Augmented<N, M>,
    params: &DrydenParams,
    v_mps: f64,
) -> GustRows<N> {
    let mut r = GustRows {
        cg: SMatrix::zeros(),
        kx: SMatrix::zeros(),
        kn: SMatrix::zeros(),
    };
    for (a, axis) in Axis::ALL.into_iter().enumerate() {
        let mf = ModalFilter::new(params, axis, v_mps);
        for i in 0..mf.n {
            let k = VK_OFFSETS[a] + i;
            m.f[(k, k)] = -mf.omega[i];
            m.g[(k, a)] = mf.omega[i];
            r.cg[(a, k)] = mf.c[i];
            r.kx[(a, k)] = -mf.c[i] * mf.omega[i];
            r.kn[(a, a)] += mf.c[i] * mf.omega[i];
        }
    }
    r
}

/// The rotational gusts at z[rot..rot + 3], the aircraft rows z[0..8] (driven by the
/// gusts through the wind columns of B and, with rotational gusts, by B_rot), the held
/// states, and H.
#[allow(clippy::too_many_arguments)]
pub(super) fn couple<const N: usize, const M: usize>(
    m: &mut Augmented<N, M>,
    gr: &GustRows<N>,
    rot: usize,
    lin: &LinearModel,
    params: &DrydenParams,
    v_mps: f64,
    fixed: FixedStates,
    rotational: bool,
) {
    let (cg, kx, kn) = (&gr.cg, &gr.kx, &gr.kn);
    let (f, g) = (&mut m.f, &mut m.g);
    // Rotational gusts: ṗ = k_p n_p − a_p p, q̇ = a_q(−ẇ_g/V − q), ṙ = a_r(v̇_g/V − r),
    // with ġ = Kx z + Kn n; decoupled (−1, no input) when the cell has none.
    for j in 0..3 {
        f[(rot + j, rot + j)] = -1.0;
    }
    if rotational {
        let k = RotCoeffs::new(params, v_mps, B_M);
        f[(rot, rot)] = -k.a_p;
        g[(rot, 3)] = k.k_p;
        for (row, a, lag, sign) in [(rot + 1, 2usize, k.a_q, -1.0), (rot + 2, 1, k.a_r, 1.0)] {
            let c = sign * lag * k.inv_v;
            for j in 0..N {
                f[(row, j)] += c * kx[(a, j)];
            }
            for n in 0..NN {
                g[(row, n)] += c * kn[(a, n)];
            }
            f[(row, row)] = -lag;
        }
    }
    // Aircraft rows.
    for (r, &xi) in RESPONSE_STATES.iter().enumerate() {
        if rotational {
            for j in 0..3 {
                f[(r, rot + j)] += lin.b_rot[(xi, j)];
            }
        }
        for (c, &xj) in RESPONSE_STATES.iter().enumerate() {
            f[(r, c)] = lin.a[(xi, xj)];
        }
        for a in 0..3 {
            let bw = lin.b[(xi, iu::UW + a)];
            let bwd = lin.b[(xi, iu::UWDOT + a)];
            for k in 0..N {
                f[(r, k)] += bw * cg[(a, k)] + bwd * kx[(a, k)];
            }
            for k in 0..NN {
                g[(r, k)] += bwd * kn[(a, k)];
            }
        }
    }
    for (r, &xi) in RESPONSE_STATES.iter().enumerate() {
        if fixed.contains(xi) {
            f.set_row(r, &SMatrix::<f64, 1, N>::zeros());
            f[(r, r)] = -1.0;
            g.set_row(r, &SMatrix::<f64, 1, NN>::zeros());
        }
    }
    let h = &mut m.h;
    for a in 0..3 {
        h.set_row(a, &cg.row(a));
    }
    for (r, _) in RESPONSE_STATES.iter().enumerate() {
        h[(3 + r, r)] = 1.0;
    }
    let nz = crate::linearize::OUTPUT_NAMES
        .iter()
        .position(|n| *n == "nz_g")
        .expect("nz_g is an output of the linear model");
    for (c, &xj) in RESPONSE_STATES.iter().enumerate() {
        h[(11, c)] = lin.c[(nz, xj)];
    }
    if rotational {
        // The rotational gusts act on the aerodynamic forces directly.
        for j in 0..3 {
            h[(11, rot + j)] = lin.d_rot[(nz, j)];
        }
    }
}

/// The Dryden start: each filter's continuous stationary covariance (what the engine
/// draws from), the rotational states with their cross terms to the w, v filters from
/// the augmented filters' continuous covariance.
pub(super) fn dryden_start<const N: usize, const M: usize>(
    m: &mut Augmented<N, M>,
    params: &DrydenParams,
    v_mps: f64,
    rot: usize,
    rotational: bool,
) {
    let s = params.sigma();
    let l = params.length();
    let cu = coeffs_u(s[0], l[0], v_mps);
    let cv = coeffs_vw(s[1], l[1], v_mps);
    let cw = coeffs_vw(s[2], l[2], v_mps);
    let p_filter = &mut m.p_start;
    p_filter[(8, 8)] = stationary_u(&cu);
    for (c, i) in [(cv, 9usize), (cw, 11)] {
        let p = stationary_vw(&c);
        p_filter[(i, i)] = p[0];
        p_filter[(i + 1, i + 1)] = p[1];
    }
    if rotational {
        // The engine's stationary start: the joint covariance of each augmented
        // filter (the translational block is the filter's own, as above).
        for (r, axis_states) in [
            (RotAxis::P, None),
            (RotAxis::Q, Some(11usize)),
            (RotAxis::R, Some(9usize)),
        ] {
            let pc = rotational::state_space(params, Spectrum::Dryden, r, v_mps, B_M)
                .stationary_continuous();
            let me = rot + r.index();
            let n = pc.nrows() - 1;
            p_filter[(me, me)] = pc[(n, n)];
            if let Some(i) = axis_states {
                for j in 0..n {
                    p_filter[(me, i + j)] = pc[(n, j)];
                    p_filter[(i + j, me)] = pc[(j, n)];
                }
            }
        }
    }
}

/// The von Kármán start as the engine draws it (`Turb::init_filters`,
/// `Turb::init_rotational`): per axis ξ ~ N(0, P_ξ) with P_ξ the modal filter's
/// stationary covariance under noise held over `noise_dt_s`; each rotational state
/// y = K ξ + √(max(v, 0)) n, with K = P_yξ P_ξξ⁺ and v = P_yy − K P_ξy from the
/// augmented filter's ZOH stationary covariance (pseudo-inverse tolerance
/// 1e-14·max|P_ξξ|, the engine's), so Cov(y, ξ) = K P_ξ and Var(y) = K P_ξ Kᵀ + max(v, 0).
pub(super) fn von_karman_start<const N: usize, const M: usize>(
    m: &mut Augmented<N, M>,
    params: &DrydenParams,
    v_mps: f64,
    noise_dt_s: f64,
    rot: usize,
    rotational: bool,
) {
    let mut blocks = Vec::with_capacity(3);
    for (a, axis) in Axis::ALL.into_iter().enumerate() {
        let pz = ModalFilter::new(params, axis, v_mps).stationary_zoh(noise_dt_s);
        let o = VK_OFFSETS[a];
        for i in 0..pz.nrows() {
            for j in 0..pz.ncols() {
                m.p_start[(o + i, o + j)] = pz[(i, j)];
            }
        }
        blocks.push(pz);
    }
    if !rotational {
        return;
    }
    for r in RotAxis::ALL {
        let cov = rotational::state_space(params, Spectrum::VonKarman, r, v_mps, B_M)
            .stationary_zoh(noise_dt_s);
        let me = rot + r.index();
        let axis = match r {
            RotAxis::P => {
                m.p_start[(me, me)] = cov[(0, 0)].max(0.0);
                continue;
            }
            RotAxis::Q => 2,
            RotAxis::R => 1,
        };
        let px = &blocks[axis];
        let n = px.nrows();
        let pxx = cov.view((0, 0), (n, n)).into_owned();
        let pxy = cov.view((0, n), (n, 1)).into_owned();
        let tol = 1e-14 * pxx.amax();
        let Ok(pinv) = pxx.pseudo_inverse(tol) else {
            // A covariance always has one (tol ≥ 0); keep the rotational state
            // uncorrelated rather than panic.
            m.p_start[(me, me)] = cov[(n, n)].max(0.0);
            continue;
        };
        let gain = pxy.transpose() * pinv; // 1 × n
        let v = cov[(n, n)] - (&gain * &pxy)[(0, 0)];
        let cross = &gain * px; // Cov(y, ξ) = K P_ξ
        let o = VK_OFFSETS[axis];
        for j in 0..n {
            m.p_start[(me, o + j)] = cross[(0, j)];
            m.p_start[(o + j, me)] = cross[(0, j)];
        }
        m.p_start[(me, me)] = (&cross * gain.transpose())[(0, 0)] + v.max(0.0);
    }
}
