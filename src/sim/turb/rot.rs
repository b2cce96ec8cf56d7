//! The rotational gusts of a run ([`Rotational`]): their filters, stationary start and
//! evaluation.

use super::Turb;
use crate::model::params::B_M;
use crate::sim::ix;
use crate::sim::spec::{FilterStart, FilterVariant, TurbulenceSpec};
use crate::turbulence::rotational::{state_space, RotAxis, RotCoeffs, StateSpace};
use crate::turbulence::von_karman::MAX_STATES;
use crate::turbulence::{NoiseStream, Stream};
use nalgebra::{DMatrix, SVector};

/// The rotational gusts of a run (module [`crate::turbulence::rotational`]): the p_g
/// filter driven by its own held noise, the q_g and r_g lags driven by the rates of the
/// w and v gusts; states z[17] = p_g, z[18] = q_g, z[19] = r_g — or, with the discrete
/// filter, exact samples ([`RotDiscrete`]).
pub(super) struct Rotational {
    /// Constants at the trim airspeed (constant filters).
    pub(super) c0: RotCoeffs,
    pub(super) stream: NoiseStream,
    /// Held noise in force at the p_g filter's input.
    pub(super) w_p: f64,
    /// The discrete filter's samples.
    pub(super) disc: Option<RotDiscrete>,
}

/// The rotational gusts of the discrete filter: exact samples every noise_dt of the
/// augmented continuous filters (p's own; w's or v's followed by the q or r lag), drawn
/// jointly with the translational samples they follow, and interpolated linearly
/// between samples as the translational gusts are. The translational samples are drawn
/// exactly as without rotational gusts (x_{k+1} = Φ_x x_k + S η_k); the lag's sample is
/// then its exact conditional given them: y_{k+1} = Φ_yx x_k + Φ_yy y_k + G η_k + s ζ_k
/// with, from the augmented innovation covariance Q = P − Φ P Φᵀ (P the continuous
/// stationary covariance), G = S⁺ Q_xy (Cov(e_y, η)) and s² = Q_yy − |G|², ζ_k from the
/// lag's own stream (`TurbQ`, `TurbR`); p: y_{k+1} = φ y_k + s ζ_k (stream `TurbP`).
pub(super) struct RotDiscrete {
    /// p: φ = e^(−a_p Δt) and the innovation's standard deviation.
    p: (f64, f64),
    /// The q lag (after the w filter) and the r lag (after the v filter).
    lags: [LagStep; 2],
    /// The lags' own innovation streams.
    streams: [NoiseStream; 2],
    /// Samples [p q r] at sample k and k + 1.
    y: [f64; 3],
    y_next: [f64; 3],
    /// Time of sample k [s].
    t_k: f64,
    dt: f64,
}

/// One lag's exact step given its translational filter's ([`RotDiscrete`]).
struct LagStep {
    /// Φ_yx (over the translational states), Φ_yy.
    phi_x: [f64; MAX_STATES],
    phi_y: f64,
    /// G: the weights of the translational innovations η.
    gain: [f64; MAX_STATES],
    /// s.
    sd: f64,
}

impl LagStep {
    /// For the augmented filter `ss` (translational states first, the lag last) whose
    /// translational innovations are S η (`s`: n × n) over `dt_s`.
    fn new(ss: &StateSpace, s: &DMatrix<f64>, dt_s: f64) -> Self {
        let n = ss.a.nrows() - 1;
        let phi = (&ss.a * dt_s).exp();
        let p = ss.stationary_continuous();
        let q = &p - &phi * &p * phi.transpose();
        let qxy = q.view((0, n), (n, 1)).into_owned();
        let tol = 1e-12 * s.amax();
        let g = s
            .clone()
            .pseudo_inverse(tol)
            .expect("a square root has a pseudo-inverse")
            * qxy;
        let mut out = LagStep {
            phi_x: [0.0; MAX_STATES],
            phi_y: phi[(n, n)],
            gain: [0.0; MAX_STATES],
            sd: (q[(n, n)] - g.norm_squared()).max(0.0).sqrt(),
        };
        for i in 0..n {
            out.phi_x[i] = phi[(n, i)];
            out.gain[i] = g[i];
        }
        out
    }

    fn step(&self, x: &[f64], y: f64, eta: &[f64], zeta: f64) -> f64 {
        let mut v = self.phi_y * y;
        for i in 0..x.len() {
            v += self.phi_x[i] * x[i] + self.gain[i] * eta[i];
        }
        v + self.sd * zeta
    }
}

impl RotDiscrete {
    /// For filters of `params` with `spectrum` at `v_mps`, sampled every `dt_s`, the
    /// translational innovations of v and w being `s_v` η, `s_w` η.
    pub(super) fn new(
        spec: &TurbulenceSpec,
        v_mps: f64,
        s_v: &DMatrix<f64>,
        s_w: &DMatrix<f64>,
        seed: u64,
        replicate: u64,
    ) -> Self {
        let (p, dt) = (&spec.params, spec.noise_dt_s);
        let k = RotCoeffs::new(p, v_mps, B_M);
        let phi_p = (-k.a_p * dt).exp();
        let var_p = k.k_p * k.k_p / (2.0 * k.a_p);
        let lag = |rot, s| LagStep::new(&state_space(p, spec.spectrum, rot, v_mps, B_M), s, dt);
        RotDiscrete {
            p: (phi_p, (var_p * (1.0 - phi_p * phi_p)).sqrt()),
            lags: [lag(RotAxis::Q, s_w), lag(RotAxis::R, s_v)],
            streams: [
                NoiseStream::new(seed, replicate, Stream::TurbQ),
                NoiseStream::new(seed, replicate, Stream::TurbR),
            ],
            y: [0.0; 3],
            y_next: [0.0; 3],
            t_k: 0.0,
            dt,
        }
    }

    /// The samples at time t (linear between k and k + 1).
    fn at(&self, t: f64) -> [f64; 3] {
        let s = (t - self.t_k) / self.dt;
        std::array::from_fn(|i| self.y[i] + (self.y_next[i] - self.y[i]) * s)
    }
}

/// First state of the rotational gusts in z.
pub(in crate::sim) const ROT0: usize = 17;

impl Turb {
    /// The rotational states z[17..20]: zero, or (stationary start) drawn from their
    /// stationary distribution given the w and v filter states already drawn (x_r =
    /// P_rx P_xx⁺ x + √(P_rr − P_rx P_xx⁺ P_xr) n, one draw each from the stream
    /// InitRot), with the covariance of the augmented filter the translational states
    /// were drawn from: continuous for Dryden, at the sample instants for von Kármán.
    pub(super) fn init_rotational<const N: usize>(
        &mut self,
        z: &mut SVector<f64, N>,
        seed: u64,
        replicate: u64,
    ) {
        if self.rot.is_none() {
            return;
        }
        let mut y0 = [0.0; 3];
        if self.spec.start == FilterStart::Stationary {
            let mut init = NoiseStream::new(seed, replicate, Stream::InitRot);
            for rot in RotAxis::ALL {
                y0[rot.index()] = self.conditional_start(rot, z, &mut init);
            }
        }
        let Some(d) = self.rot.as_mut().and_then(|r| r.disc.as_mut()) else {
            for (i, y) in y0.into_iter().enumerate() {
                z[ROT0 + i] = y;
            }
            return;
        };
        d.y = y0;
        d.t_k = 0.0;
        self.rot_next();
    }

    /// One stationary rotational state given the translational ones already drawn (see
    /// [`Turb::init_rotational`]).
    fn conditional_start<const N: usize>(
        &self,
        rot: RotAxis,
        z: &SVector<f64, N>,
        init: &mut NoiseStream,
    ) -> f64 {
        let ss = state_space(&self.spec.params, self.spec.spectrum, rot, self.v0, B_M);
        // The covariance the translational states were drawn from: of the per-step
        // process, of the von Kármán filters at the held-noise sample instants, else
        // (Dryden filters, every discrete filter) the continuous one.
        let cov = match (
            self.per_step_hold(),
            self.vk.is_some() && !self.spec.filter.is_sampled(),
        ) {
            (Some((h, k)), _) => ss.stationary_zoh(h) * k,
            (None, true) => ss.stationary_zoh(self.spec.noise_dt_s),
            (None, false) => ss.stationary_continuous(),
        };
        let (x, m) = match rot_axis(rot) {
            None => ([0.0; MAX_STATES], 0),
            Some(a) => self.translational_states(a, Some([z[12 + 2 * a - 1], z[12 + 2 * a]])),
        };
        let (mean, var) = if m == 0 {
            (0.0, cov[(0, 0)])
        } else {
            let pxx = cov.view((0, 0), (m, m)).into_owned();
            let pxy = cov.view((0, m), (m, 1)).into_owned();
            let tol = 1e-14 * pxx.amax();
            let pinv = pxx
                .pseudo_inverse(tol)
                .expect("a covariance has a pseudo-inverse");
            let gain = pxy.transpose() * pinv;
            let mean: f64 = (0..m).map(|j| gain[(0, j)] * x[j]).sum();
            (mean, cov[(m, m)] - (gain * pxy)[(0, 0)])
        };
        mean + var.max(0.0).sqrt() * init.next()
    }

    /// The states of translational filter `a` now and how many there are: the von Kármán
    /// modal states, the discrete Dryden filter's, or (continuous Dryden filters) the two
    /// taken from z, `in_z` — which only those need.
    fn translational_states(&self, a: usize, in_z: Option<[f64; 2]>) -> ([f64; MAX_STATES], usize) {
        let mut x = [0.0; MAX_STATES];
        match (&self.vk, &self.disc) {
            (Some(vk), _) => return (vk.xi[a], vk.f[a].n),
            (None, Some(_)) => x[..2].copy_from_slice(self.dx[a].as_slice()),
            (None, None) => {
                x[..2].copy_from_slice(&in_z.expect("the continuous filters' states in z"))
            }
        }
        (x, 2)
    }

    /// The discrete filter: the rotational samples at k + 1 from those at k, the
    /// translational states at k and their innovations from k to k + 1 (`self.eta`).
    pub(super) fn rot_next(&mut self) {
        if self.rot.as_ref().is_none_or(|r| r.disc.is_none()) {
            return;
        }
        // q follows w (axis 2), r follows v (axis 1).
        let x = [2, 1].map(|a| self.translational_states(a, None));
        let eta = [self.eta[2], self.eta[1]];
        let Rotational { stream, disc, .. } = self.rot.as_mut().expect("rotational");
        let d = disc.as_mut().expect("discrete");
        d.y_next[0] = d.p.0 * d.y[0] + d.p.1 * stream.next();
        for (l, (xl, n)) in x.iter().enumerate() {
            let zeta = d.streams[l].next();
            d.y_next[1 + l] = d.lags[l].step(&xl[..*n], d.y[1 + l], &eta[l][..*n], zeta);
        }
    }

    /// The discrete filter, at sample k > 0 (time `t`): the samples move on by one.
    pub(super) fn rot_held(&mut self, t: f64) {
        if let Some(d) = self.rot.as_mut().and_then(|r| r.disc.as_mut()) {
            d.y = d.y_next;
            d.t_k = t;
            self.rot_next();
        }
    }
}

impl Turb {
    /// The rotational gusts [p_g q_g r_g] at state z, their state derivatives into dz,
    /// from the translational gust rates `gd` ([`Rotational`]); zero without them.
    #[inline(always)]
    pub(in crate::sim) fn rot_eval<const N: usize>(
        &self,
        t: f64,
        z: &SVector<f64, N>,
        dz: &mut SVector<f64, N>,
        gd: &[f64; 3],
    ) -> [f64; 3] {
        let Some(r) = &self.rot else {
            return [0.0; 3];
        };
        if let Some(d) = &r.disc {
            return d.at(t);
        }
        let c = if self.spec.filter == FilterVariant::Varying {
            RotCoeffs::new(&self.spec.params, z[ix::V], B_M)
        } else {
            r.c0
        };
        let g = [z[ROT0], z[ROT0 + 1], z[ROT0 + 2]];
        dz[ROT0] = c.k_p * r.w_p - c.a_p * g[0];
        dz[ROT0 + 1] = c.a_q * (-gd[2] * c.inv_v - g[1]);
        dz[ROT0 + 2] = c.a_r * (gd[1] * c.inv_v - g[2]);
        g
    }
}

/// The translational axis a rotational gust follows (q: w, r: v; p: none).
fn rot_axis(rot: RotAxis) -> Option<usize> {
    match rot {
        RotAxis::P => None,
        RotAxis::Q => Some(2),
        RotAxis::R => Some(1),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::spec::Spectrum;
    use crate::turbulence::dryden::{coeffs_vw, Discrete2};
    use crate::turbulence::von_karman::ModalFilter;
    use crate::turbulence::{Axis, DrydenParams};

    /// The discrete filter's rotational step is the exact discretisation of the
    /// augmented filter: its translational block is the translational filters' own
    /// discretisation (the Dryden `Discrete2` by Van Loan, the von Kármán closed form) —
    /// same state order, same Φ and Q to 1e-9 — and the joint innovation [S η; G η + s ζ]
    /// has the augmented covariance Q = P − Φ P Φᵀ (G Sᵀ = Q_yx, |G|² + s² = Q_yy, to
    /// 1e-9 of Q_yy). Defect tried: G taken as S⁺ᵀ Q_xy with S's transpose (fails the
    /// second check for Dryden, whose S is triangular).
    #[test]
    fn theory_val_discrete_rotational_step_is_the_exact_augmented_discretisation() {
        let p = DrydenParams::OLOOP2;
        let (v, dt) = (45.0, 0.01);
        for spectrum in [Spectrum::Dryden, Spectrum::VonKarman] {
            for (rot, axis) in [(RotAxis::Q, Axis::W), (RotAxis::R, Axis::V)] {
                let ss = state_space(&p, spectrum, rot, v, B_M);
                let n = ss.a.nrows() - 1;
                let (phi_x, s) = match spectrum {
                    Spectrum::Dryden => {
                        let d = Discrete2::vw(&coeffs_vw(1.0, 150.0, v), dt);
                        (
                            DMatrix::from_fn(2, 2, |i, j| d.phi[(i, j)]),
                            DMatrix::from_fn(2, 2, |i, j| d.chol_q[(i, j)]),
                        )
                    }
                    Spectrum::VonKarman => {
                        let f = ModalFilter::new(&p, axis, v);
                        let (phi, s) = f.exact_discrete(dt);
                        (
                            DMatrix::from_fn(n, n, |i, j| if i == j { phi[i] } else { 0.0 }),
                            s,
                        )
                    }
                };
                let phi = (&ss.a * dt).exp();
                let pc = ss.stationary_continuous();
                let q = &pc - &phi * &pc * phi.transpose();
                let qx = &s * s.transpose();
                let scale = qx.amax();
                let dq = (q.view((0, 0), (n, n)) - &qx).amax();
                assert!(
                    dq <= 1e-9 * scale,
                    "{spectrum:?} {rot:?}: Q_xx off by {dq} of {scale}"
                );
                let dphi = (phi.view((0, 0), (n, n)) - &phi_x).amax();
                assert!(dphi <= 1e-9, "{spectrum:?} {rot:?}: Φ_xx off by {dphi}");
                let lag = LagStep::new(&ss, &s, dt);
                let g = DMatrix::from_fn(1, n, |_, j| lag.gain[j]);
                let qyx = q.view((n, 0), (1, n)).into_owned();
                let d1 = (&g * s.transpose() - &qyx).amax();
                let g2: f64 = (0..n).map(|j| lag.gain[j] * lag.gain[j]).sum();
                let d2 = (g2 + lag.sd * lag.sd - q[(n, n)]).abs();
                assert!(
                    d1 <= 1e-9 * q[(n, n)].sqrt() * scale.sqrt(),
                    "{spectrum:?} {rot:?}: {d1}"
                );
                assert!(d2 <= 1e-9 * q[(n, n)], "{spectrum:?} {rot:?}: {d2}");
                assert!(lag.sd > 0.0 && lag.phi_y > 0.0 && lag.phi_y < 1.0);
            }
        }
    }
}
