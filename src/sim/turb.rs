//! The turbulence coupling of a run: the three Dryden filters (continuous, in the
//! integrated state z[12..17], or exactly discretised outside it), their noise streams
//! and initial state, and how the noise of each mode is fed to them
//! (module [`super`] says how noise meets the integrator). The von Kármán filters
//! (held noise) are evaluated in closed form between noise samples instead
//! ([`VonKarman`]). The rotational gusts ([`Rotational`]) are three more continuous
//! states, z[17..20], in runs that have them.

use crate::turbulence::von_karman::{sqrt_psd, ModalFilter, MAX_STATES};
use nalgebra::DMatrix;

use super::ix;
use super::spec::{FilterStart, FilterVariant, NoiseMode, TurbulenceSpec};
use crate::model::params::B_M;
use crate::turbulence::dryden::{
    coeffs_u, coeffs_vw, stationary_u, stationary_vw, Coeffs, Discrete2,
};
use crate::turbulence::generators::Recursion;
use crate::turbulence::per_step::{cholesky2, sample_variance, stationary_covariance, Predictor};
use crate::turbulence::rotational::{state_space, RotAxis, RotCoeffs};
use crate::turbulence::Axis;
use crate::turbulence::{NoiseStream, Stream};
use nalgebra::{Matrix2, SVector, Vector2};

/// Turbulence machinery of a run.
pub(super) struct Turb {
    pub(super) spec: TurbulenceSpec,
    /// Constant-coefficient filters (or the discrete design speed).
    pub(super) c0: [Coeffs; 3],
    streams: [NoiseStream; 3],
    /// White noise in force on the current segment, per axis (filter input).
    pub(super) w: [f64; 3],
    /// Discrete variant: filter states at sample k and k+1, outputs g_k, g_{k+1}.
    disc: Option<[Discrete2; 3]>,
    dx: [Vector2<f64>; 3],
    dx_next: [Vector2<f64>; 3],
    t_k: f64,
    /// Per-step noise through constant filters: the filter covariance over the run's
    /// own steps (the exact expected mean square of the gusts at every output time).
    pub(super) pred: Option<Predictor>,
    /// Variance of the per-step sample in force.
    var_w: f64,
    /// The run's fixed step, if it has one.
    fixed_step: Option<f64>,
    v0: f64,
    /// von Kármán spectrum: its modal filters (in place of the Dryden ones).
    vk: Option<VonKarman>,
    /// Another tool's discrete Dryden form (in place of the engine's filters).
    gen: Option<Generators>,
    /// Rotational gusts, when the run has them.
    rot: Option<Rotational>,
}

/// The rotational gusts of a run (module [`crate::turbulence::rotational`]): the p_g
/// filter driven by its own held noise, the q_g and r_g lags driven by the rates of the
/// w and v gusts; states z[17] = p_g, z[18] = q_g, z[19] = r_g.
struct Rotational {
    /// Constants at the trim airspeed (constant filters).
    c0: RotCoeffs,
    stream: NoiseStream,
    /// Held noise in force at the p_g filter's input.
    w_p: f64,
}

/// First state of the rotational gusts in z.
pub(super) const ROT0: usize = 17;

/// Another tool's discrete form ([`crate::turbulence::generators`]) run every noise_dt,
/// the gust interpolated linearly between its samples (as the discrete filter).
struct Generators {
    r: [Recursion; 3],
    /// State of the sample to generate next.
    x: [Vector2<f64>; 3],
    /// Outputs at samples k and k + 1.
    g: [f64; 3],
    g_next: [f64; 3],
}

impl Generators {
    /// The next sample of every axis (one N(0, 1) draw per axis from its stream):
    /// g_k = c·x_k + d η_k, x_{k+1} = Φ x_k + γ η_k.
    fn sample(&mut self, streams: &mut [NoiseStream; 3]) -> [f64; 3] {
        std::array::from_fn(|a| {
            let (r, eta) = (&self.r[a], streams[a].next());
            let g = r.c.dot(&self.x[a]) + r.d * eta;
            self.x[a] = r.phi * self.x[a] + r.gamma * eta;
            g
        })
    }
}

/// The von Kármán filters of a run in modal form ([`ModalFilter`]), evaluated in closed
/// form: with the noise w held over a segment from t₀, each state is
/// ξ_i(t₀ + τ) = w + (ξ_i(t₀) − w) e^(−ω_i τ), exact at any τ. Integrating them instead
/// would make an explicit integrator unstable (the fastest pole is ≈ 1 260 V/L).
///
/// Airspeed-varying filters: ω_i(V) = ω_i(V₀)·V/V₀ and c_i(V) = c_i(V₀)·√(V₀/V) (the
/// poles scale with V/L, the gain σ√(L/V) with V^(−1/2)), so ξ̇_i = ω_i(V)(w − ξ_i) has
/// the closed form above in the clock θ = s/V₀ instead of t, s = ∫V dt the distance
/// flown through the air (integrated in z[[`AIR_PATH`]]): exact for any V(t).
struct VonKarman {
    f: [ModalFilter; 3],
    /// States at the start of the segment in force.
    xi: [[f64; MAX_STATES]; 3],
    /// The clock at the start of the segment in force: t [s], or s/V₀ [s] (varying).
    t0: f64,
    /// The discrete variant: exact samples of the continuous process every noise_dt,
    /// the gust interpolated linearly between them (as the Dryden discrete filter).
    disc: Option<VkDiscrete>,
    /// Airspeed-varying coefficients (the clock is the air path).
    varying: bool,
    /// The airspeed the filters `f` are made for [m/s].
    v0: f64,
}

/// In von Kármán runs the Dryden filters' slots z[12..17] are unused; with the
/// airspeed-varying filter z[12] integrates the distance flown through the air,
/// ṡ = V [m] (the filters' clock, [`VonKarman`]).
pub(super) const AIR_PATH: usize = 12;

/// Exact discretisation of the von Kármán filters ([`ModalFilter::exact_discrete`]).
struct VkDiscrete {
    phi: [[f64; MAX_STATES]; 3],
    /// Square roots of the per-sample noise covariances.
    s: [DMatrix<f64>; 3],
    /// States at the next sample.
    xi_next: [[f64; MAX_STATES]; 3],
    dt: f64,
}

impl VkDiscrete {
    /// The states one sample after `xi`, drawing one N(0, 1) per state from each axis
    /// stream.
    fn step(
        &self,
        f: &[ModalFilter; 3],
        xi: &[[f64; MAX_STATES]; 3],
        streams: &mut [NoiseStream; 3],
    ) -> [[f64; MAX_STATES]; 3] {
        let mut out = [[0.0; MAX_STATES]; 3];
        for a in 0..3 {
            let n = f[a].n;
            let eta: Vec<f64> = (0..n).map(|_| streams[a].next()).collect();
            for i in 0..n {
                out[a][i] = self.phi[a][i] * xi[a][i]
                    + (0..n).map(|k| self.s[a][(i, k)] * eta[k]).sum::<f64>();
            }
        }
        out
    }
}

/// The gust of a modal filter with states `xi`.
fn output(f: &ModalFilter, xi: &[f64; MAX_STATES]) -> f64 {
    (0..f.n).map(|i| f.c[i] * xi[i]).sum()
}

impl VonKarman {
    /// The filters' clock at time `t` with air path `air_path_m` ([`VonKarman`]).
    fn clock(&self, t: f64, air_path_m: f64) -> f64 {
        if self.varying {
            air_path_m / self.v0
        } else {
            t
        }
    }

    /// Gust and gust rate of axis `a` at time `t`, clock `theta`, airspeed `v` (read by
    /// the varying filters only), noise `w` in force.
    #[inline(always)]
    fn eval(&self, a: usize, t: f64, theta: f64, v: f64, w: f64) -> (f64, f64) {
        let (f, x0) = (&self.f[a], &self.xi[a]);
        if let Some(d) = &self.disc {
            let g0 = output(f, x0);
            let gd = (output(f, &d.xi_next[a]) - g0) / d.dt;
            return (g0 + gd * (t - self.t0), gd);
        }
        let tau = theta - self.t0;
        let (mut g, mut gd) = (0.0, 0.0);
        for i in 0..f.n {
            let d = (x0[i] - w) * (-f.omega[i] * tau).exp();
            g += f.c[i] * (w + d);
            gd -= f.c[i] * f.omega[i] * d;
        }
        if self.varying {
            // c_i(V) = c_i(V₀)√(V₀/V); the rate also carries dθ/dt = V/V₀ (the terms in
            // V̇ are left out, as the varying Dryden filters leave them out).
            let k = (self.v0 / v).sqrt();
            return (g * k, gd * k * (v / self.v0));
        }
        (g, gd)
    }

    /// Advance every state to clock `theta` under the noise `w` in force.
    fn advance(&mut self, theta: f64, w: [f64; 3]) {
        let tau = theta - self.t0;
        for a in 0..3 {
            let f = &self.f[a];
            for i in 0..f.n {
                self.xi[a][i] = w[a] + (self.xi[a][i] - w[a]) * (-f.omega[i] * tau).exp();
            }
        }
        self.t0 = theta;
    }
}

impl Turb {
    pub(super) fn new(
        spec: &TurbulenceSpec,
        v0: f64,
        seed: u64,
        replicate: u64,
        fixed_step: Option<f64>,
    ) -> Self {
        let p = &spec.params;
        let c0 = [
            coeffs_u(p.sigma_u_mps, p.l_u_m, v0),
            coeffs_vw(p.sigma_v_mps, p.l_v_m, v0),
            coeffs_vw(p.sigma_w_mps, p.l_w_m, v0),
        ];
        let streams = [
            NoiseStream::new(seed, replicate, Stream::TurbU),
            NoiseStream::new(seed, replicate, Stream::TurbV),
            NoiseStream::new(seed, replicate, Stream::TurbW),
        ];
        let disc =
            (spec.filter == FilterVariant::Discrete && spec.spectrum.is_dryden()).then(|| {
                [
                    Discrete2::u(&c0[0], spec.noise_dt_s),
                    Discrete2::vw(&c0[1], spec.noise_dt_s),
                    Discrete2::vw(&c0[2], spec.noise_dt_s),
                ]
            });
        let vk = (spec.spectrum == super::spec::Spectrum::VonKarman).then(|| {
            let f = Axis::ALL.map(|a| ModalFilter::new(p, a, v0));
            let disc = (spec.filter == FilterVariant::Discrete).then(|| {
                let d = f.map(|f| f.exact_discrete(spec.noise_dt_s));
                VkDiscrete {
                    phi: std::array::from_fn(|a| d[a].0),
                    s: d.map(|d| d.1),
                    xi_next: [[0.0; MAX_STATES]; 3],
                    dt: spec.noise_dt_s,
                }
            });
            VonKarman {
                f,
                xi: [[0.0; MAX_STATES]; 3],
                t0: 0.0,
                disc,
                varying: spec.filter == FilterVariant::Varying,
                v0,
            }
        });
        let gen = spec.filter.form().map(|form| Generators {
            r: std::array::from_fn(|a| Recursion::new(form, p, a, v0, spec.noise_dt_s)),
            x: [Vector2::zeros(); 3],
            g: [0.0; 3],
            g_next: [0.0; 3],
        });
        let rot = spec.rotational.then(|| Rotational {
            c0: RotCoeffs::new(p, v0, B_M),
            stream: NoiseStream::new(seed, replicate, Stream::TurbP),
            w_p: 0.0,
        });
        Turb {
            rot,
            vk,
            gen,
            spec: spec.clone(),
            c0,
            streams,
            w: [0.0; 3],
            disc,
            dx: [Vector2::zeros(); 3],
            dx_next: [Vector2::zeros(); 3],
            t_k: 0.0,
            pred: None,
            var_w: 1.0,
            fixed_step,
            v0,
        }
    }

    fn per_step_mode(&self) -> bool {
        self.spec.noise != NoiseMode::Held && self.disc.is_none()
    }

    /// Per-step noise at a fixed step h: (h, k) such that the per-step process's
    /// stationary covariance is k times that of the same filters driven by noise held
    /// over h with unit intensity (variance 1/h): k = h · the sample variance
    /// ([`sample_variance`]: 1 for `per-step-scaled`, h for `per-step`).
    fn per_step_hold(&self) -> Option<(f64, f64)> {
        let h = self.fixed_step.filter(|_| self.per_step_mode())?;
        Some((
            h,
            h * sample_variance(self.spec.noise == NoiseMode::PerStepScaled, h),
        ))
    }

    /// The stationary state covariance the filters start from: of the held-noise
    /// (unit-intensity) filters, or — per-step noise at a fixed step — of the per-step
    /// process as made (docs/design/turbulence.md §2.3: the start must be the process's
    /// own stationary state).
    fn stationary_covariances(&self) -> [Matrix2<f64>; 3] {
        match (self.per_step_mode(), self.fixed_step) {
            (true, Some(h)) => Axis::ALL.map(|ax| {
                stationary_covariance(
                    &self.spec.params,
                    ax,
                    self.v0,
                    h,
                    self.spec.noise == NoiseMode::PerStepScaled,
                )
            }),
            _ => {
                let pu = stationary_u(&self.c0[0]);
                let mut p = [Matrix2::new(pu, 0.0, 0.0, 0.0); 3];
                for a in 1..3 {
                    let d = stationary_vw(&self.c0[a]);
                    p[a] = Matrix2::new(d[0], 0.0, 0.0, d[1]);
                }
                p
            }
        }
    }

    /// Initial filter state (continuous variants: into z; discrete: internal), then
    /// that of the rotational gusts.
    pub(super) fn init<const N: usize>(
        &mut self,
        z: &mut SVector<f64, N>,
        seed: u64,
        replicate: u64,
    ) {
        self.init_filters(z, seed, replicate);
        self.init_rotational(z, seed, replicate);
    }

    /// The rotational states z[17..20]: zero, or (stationary start) drawn from their
    /// stationary distribution given the w and v filter states already drawn (x_r =
    /// P_rx P_xx⁺ x + √(P_rr − P_rx P_xx⁺ P_xr) n, one draw each from the stream
    /// InitRot), with the covariance of the augmented filter the translational states
    /// were drawn from: continuous for Dryden, at the sample instants for von Kármán.
    fn init_rotational<const N: usize>(
        &mut self,
        z: &mut SVector<f64, N>,
        seed: u64,
        replicate: u64,
    ) {
        if self.rot.is_none() || self.spec.start != FilterStart::Stationary {
            return;
        }
        let mut init = NoiseStream::new(seed, replicate, Stream::InitRot);
        for rot in RotAxis::ALL {
            let ss = state_space(&self.spec.params, self.spec.spectrum, rot, self.v0, B_M);
            let cov = match (&self.vk, self.per_step_hold()) {
                (_, Some((h, k))) => ss.stationary_zoh(h) * k,
                (None, None) => ss.stationary_continuous(),
                (Some(_), None) => ss.stationary_zoh(self.spec.noise_dt_s),
            };
            let axis = match rot {
                RotAxis::P => None,
                RotAxis::Q => Some(2),
                RotAxis::R => Some(1),
            };
            let x: Vec<f64> = match (axis, &self.vk) {
                (None, _) => vec![],
                (Some(a), Some(vk)) => vk.xi[a][..vk.f[a].n].to_vec(),
                (Some(a), None) => vec![z[12 + 2 * a - 1], z[12 + 2 * a]],
            };
            let m = x.len();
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
            z[ROT0 + rot.index()] = mean + var.max(0.0).sqrt() * init.next();
        }
    }

    /// Initial state of the translational filters.
    fn init_filters<const N: usize>(&mut self, z: &mut SVector<f64, N>, seed: u64, replicate: u64) {
        let stationary = self.spec.start == FilterStart::Stationary;
        let mut init = [
            NoiseStream::new(seed, replicate, Stream::InitU),
            NoiseStream::new(seed, replicate, Stream::InitV),
            NoiseStream::new(seed, replicate, Stream::InitW),
        ];
        let hold = self.per_step_hold();
        let per_step_constant = self.per_step_mode() && self.spec.filter == FilterVariant::Constant;
        if let Some(vk) = self.vk.as_mut() {
            // The stationary state at the sample instants of the process as made: of the
            // filters driven by noise held over noise_dt (or per-step noise over the
            // fixed step), or (discrete) of the continuous process; x = S n with
            // S Sᵀ = P, one draw per state.
            vk.t0 = 0.0;
            let mut p0 = vk.f.map(|f| DMatrix::zeros(f.n, f.n));
            vk.xi = [[0.0; MAX_STATES]; 3];
            if stationary {
                for (a, f) in vk.f.iter().enumerate() {
                    let p = match (vk.disc.is_some(), hold) {
                        (true, _) => f.stationary_continuous(),
                        (false, Some((h, k))) => f.stationary_zoh(h) * k,
                        (false, None) => f.stationary_zoh(self.spec.noise_dt_s),
                    };
                    let s = sqrt_psd(&p);
                    let n: Vec<f64> = (0..f.n).map(|_| init[a].next()).collect();
                    for i in 0..f.n {
                        vk.xi[a][i] = (0..f.n).map(|k| s[(i, k)] * n[k]).sum();
                    }
                    p0[a] = p;
                }
            }
            if per_step_constant {
                self.pred = Some(Predictor::von_karman(&vk.f, &p0));
            }
            if let Some(d) = vk.disc.as_ref() {
                let next = d.step(&vk.f, &vk.xi, &mut self.streams);
                vk.disc.as_mut().expect("discrete").xi_next = next;
            }
            return;
        }
        if let Some(gn) = self.gen.as_mut() {
            // The form's own stationary state (x = L n, L Lᵀ = P; two draws per axis);
            // zero where it has none (an unstable recursion: only reachable when the
            // speed comes from an initial-condition file, validation refuses it else).
            for a in 0..3 {
                let n = Vector2::new(init[a].next(), init[a].next());
                gn.x[a] = match gn.r[a].stationary().filter(|_| stationary) {
                    Some(p) => cholesky2(&p) * n,
                    None => Vector2::zeros(),
                };
            }
            gn.g = gn.sample(&mut self.streams);
            gn.g_next = gn.sample(&mut self.streams);
            self.t_k = 0.0;
            return;
        }
        let mut x0 = [Vector2::zeros(); 3];
        let p0 = if stationary {
            self.stationary_covariances()
        } else {
            [Matrix2::zeros(); 3]
        };
        if stationary && self.per_step_mode() && self.fixed_step.is_some() {
            // Correlated states: x = L n with L Lᵀ = P (one draw for u, two for v, w).
            x0[0][0] = p0[0][(0, 0)].sqrt() * init[0].next();
            for a in 1..3 {
                let l = cholesky2(&p0[a]);
                x0[a] = l * Vector2::new(init[a].next(), init[a].next());
            }
        } else if stationary {
            x0[0][0] = stationary_u(&self.c0[0]).sqrt() * init[0].next();
            for a in 1..3 {
                let p = stationary_vw(&self.c0[a]);
                x0[a] = Vector2::new(p[0].sqrt() * init[a].next(), p[1].sqrt() * init[a].next());
            }
        }
        if self.per_step_mode() && self.spec.filter == FilterVariant::Constant {
            self.pred = Some(Predictor::new(&self.spec.params, self.v0, p0));
        }
        if self.disc.is_some() {
            self.dx = x0;
            self.t_k = 0.0;
            self.dx_next = self.disc_step(&x0);
        } else {
            z[12] = x0[0][0];
            z[13] = x0[1][0];
            z[14] = x0[1][1];
            z[15] = x0[2][0];
            z[16] = x0[2][1];
        }
    }

    fn disc_step(&mut self, x: &[Vector2<f64>; 3]) -> [Vector2<f64>; 3] {
        let d = self.disc.as_ref().expect("discrete variant");
        let mut out = [Vector2::zeros(); 3];
        for a in 0..3 {
            let eta = if d[a].order == 1 {
                Vector2::new(self.streams[a].next(), 0.0)
            } else {
                Vector2::new(self.streams[a].next(), self.streams[a].next())
            };
            out[a] = d[a].phi * x[a] + d[a].chol_q * eta;
        }
        out
    }

    /// Held noise / discrete: the sample for the segment starting at sample k (at time
    /// `t`, air path `air_path_m`: z[[`AIR_PATH`]]).
    pub(super) fn held(&mut self, k: u64, t: f64, air_path_m: f64) {
        if let Some(gn) = self.gen.as_mut() {
            if k > 0 {
                gn.g = gn.g_next;
                gn.g_next = gn.sample(&mut self.streams);
            }
            self.t_k = t;
            return;
        }
        if self.disc.is_some() {
            if k > 0 {
                self.dx = self.dx_next;
                let x = self.dx;
                self.dx_next = self.disc_step(&x);
            }
            self.t_k = t;
        } else {
            if let Some(vk) = self.vk.as_mut() {
                if let Some(d) = vk.disc.as_ref() {
                    if k > 0 {
                        vk.xi = d.xi_next;
                        let next = d.step(&vk.f, &vk.xi, &mut self.streams);
                        vk.disc.as_mut().expect("discrete").xi_next = next;
                    }
                    vk.t0 = t;
                    return;
                }
                vk.advance(vk.clock(t, air_path_m), self.w);
            }
            let s = 1.0 / self.spec.noise_dt_s.sqrt();
            for a in 0..3 {
                // Sample k of the axis stream; sequential access needs no seek (a seek
                // regenerates a ChaCha block: 17 % of a run before this check).
                if self.streams[a].position() != k {
                    self.streams[a].seek(k);
                }
                self.w[a] = self.streams[a].next() * s;
            }
            if let Some(r) = self.rot.as_mut() {
                if r.stream.position() != k {
                    r.stream.seek(k);
                }
                r.w_p = r.stream.next() * s;
            }
        }
    }

    /// Per-step modes: a fresh sample (scaled by 1/√h when asked) for the step from
    /// time `t` (air path `air_path_m`); the von Kármán filters first advanced to it
    /// under the sample of the step before.
    pub(super) fn per_step(&mut self, t: f64, air_path_m: f64, h: Option<f64>) {
        let s = match (self.spec.noise, h) {
            (NoiseMode::PerStepScaled, Some(h)) if h > 0.0 => 1.0 / h.sqrt(),
            _ => 1.0,
        };
        if let Some(vk) = self.vk.as_mut() {
            vk.advance(vk.clock(t, air_path_m), self.w);
        }
        self.var_w = s * s;
        for a in 0..3 {
            self.w[a] = self.streams[a].next() * s;
        }
        if let Some(r) = self.rot.as_mut() {
            r.w_p = r.stream.next() * s;
        }
    }

    /// Per-step modes: the sample in force was held over an accepted step of `h_s`.
    pub(super) fn per_step_taken(&mut self, h_s: f64) {
        if let Some(p) = self.pred.as_mut() {
            p.step(h_s, self.var_w);
        }
    }

    /// Gust velocities and rates (body axes) and filter-state derivatives at (t, z).
    #[inline(always)]
    pub(super) fn eval<const N: usize>(
        &self,
        t: f64,
        z: &SVector<f64, N>,
        dz: &mut SVector<f64, N>,
    ) -> ([f64; 3], [f64; 3]) {
        if let Some(d) = &self.disc {
            let dt = self.spec.noise_dt_s;
            let mut g = [0.0; 3];
            let mut gd = [0.0; 3];
            for a in 0..3 {
                let g0 = d[a].c.dot(&self.dx[a]);
                let g1 = d[a].c.dot(&self.dx_next[a]);
                gd[a] = (g1 - g0) / dt;
                g[a] = g0 + gd[a] * (t - self.t_k);
            }
            return (g, gd);
        }
        if let Some(gn) = &self.gen {
            let dt = self.spec.noise_dt_s;
            let mut g = [0.0; 3];
            let mut gd = [0.0; 3];
            for a in 0..3 {
                gd[a] = (gn.g_next[a] - gn.g[a]) / dt;
                g[a] = gn.g[a] + gd[a] * (t - self.t_k);
            }
            for d in dz.iter_mut().skip(12).take(5) {
                *d = 0.0;
            }
            return (g, gd);
        }
        if let Some(vk) = &self.vk {
            for d in dz.iter_mut().skip(12).take(5) {
                *d = 0.0;
            }
            let (theta, v) = if vk.varying {
                dz[AIR_PATH] = z[ix::V];
                (z[AIR_PATH] / vk.v0, z[ix::V])
            } else {
                (t, vk.v0)
            };
            let mut g = [0.0; 3];
            let mut gd = [0.0; 3];
            for a in 0..3 {
                (g[a], gd[a]) = vk.eval(a, t, theta, v, self.w[a]);
            }
            return (g, gd);
        }
        let p = &self.spec.params;
        let c = if self.spec.filter == FilterVariant::Varying {
            let v = z[ix::V];
            [
                coeffs_u(p.sigma_u_mps, p.l_u_m, v),
                coeffs_vw(p.sigma_v_mps, p.l_v_m, v),
                coeffs_vw(p.sigma_w_mps, p.l_w_m, v),
            ]
        } else {
            self.c0
        };
        let x = [z[12], z[13], z[14], z[15], z[16]];
        let (dx, g, gd) = continuous_filters(&c, self.w, x);
        for (k, d) in dx.into_iter().enumerate() {
            dz[12 + k] = d;
        }
        (g, gd)
    }
}

impl Turb {
    /// The rotational gusts [p_g q_g r_g] at state z, their state derivatives into dz,
    /// from the translational gust rates `gd` ([`Rotational`]); zero without them.
    #[inline(always)]
    pub(super) fn rot_eval<const N: usize>(
        &self,
        z: &SVector<f64, N>,
        dz: &mut SVector<f64, N>,
        gd: &[f64; 3],
    ) -> [f64; 3] {
        let Some(r) = &self.rot else {
            return [0.0; 3];
        };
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

/// The continuous Dryden filters with coefficients `c` (u, v, w), white noise `w` in
/// force and states `x` = z[12..17] (u: x; v, w: x1, x2): state derivatives, gust
/// velocities and gust rates — for one run (`f64`) or runs in lanes.
#[inline(always)]
pub(super) fn continuous_filters<T: crate::model::real::Real>(
    c: &[Coeffs; 3],
    w: [T; 3],
    x: [T; 5],
) -> ([T; 5], [T; 3], [T; 3]) {
    // u: ẋ = w − a x, g = b0 x.
    let xd = w[0] - x[0] * c[0].a0;
    let mut dx = [xd; 5];
    let mut g = [x[0] * c[0].b0; 3];
    let mut gd = [xd * c[0].b0; 3];
    // v, w: ẋ1 = x2, ẋ2 = w − a0 x1 − a1 x2, g = b0 x1 + b1 x2.
    for (a, i) in [(1usize, 1usize), (2, 3)] {
        let (x1, x2) = (x[i], x[i + 1]);
        let x2d = w[a] - x1 * c[a].a0 - x2 * c[a].a1;
        dx[i] = x2;
        dx[i + 1] = x2d;
        g[a] = x1 * c[a].b0 + x2 * c[a].b1;
        gd[a] = x2 * c[a].b0 + x2d * c[a].b1;
    }
    (dx, g, gd)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::spec::Spectrum;

    /// The airspeed-varying von Kármán filters against an independent computation: the
    /// modal ODE ξ̇_i = ω_i(V)(w − ξ_i) integrated by RK4 at 1/200 of a noise sample
    /// under a prescribed V(t) = 45 + 12 sin(0.7 t), with ω_i(V) and the gust
    /// g = Σ c_i(V) ξ_i of the filter built from scratch at the current V
    /// ([`ModalFilter::new`]), the rate Σ c_i(V) ξ̇_i. The engine's closed form in the
    /// air path s = ∫V dt (given exactly) agrees to 1e-9 of the gust's scale over 300
    /// samples. Defects tried: the gains scaled by V₀/V instead of √(V₀/V); the rate
    /// without its factor V/V₀; the clock t instead of s/V₀ (each fails).
    #[test]
    fn theory_val_varying_von_karman_is_the_filter_at_the_current_airspeed() {
        let spec = TurbulenceSpec {
            spectrum: Spectrum::VonKarman,
            filter: FilterVariant::Varying,
            start: FilterStart::Zero,
            ..TurbulenceSpec::oloop2()
        };
        let v = |t: f64| 45.0 + 12.0 * (0.7 * t).sin();
        let s_of = |t: f64| 45.0 * t + 12.0 / 0.7 * (1.0 - (0.7 * t).cos());
        let mut tb = Turb::new(&spec, v(0.0), 3, 1, None);
        let mut z = SVector::<f64, { crate::sim::NZ }>::zeros();
        tb.init(&mut z, 3, 1);
        let filters = |v: f64| Axis::ALL.map(|a| ModalFilter::new(&spec.params, a, v));
        let dt = spec.noise_dt_s;
        let mut xi = [[0.0; MAX_STATES]; 3];
        let sub = 200;
        let hs = dt / sub as f64;
        let (mut worst, mut scale) = (0.0f64, 0.0f64);
        for k in 0..300u64 {
            let t0 = k as f64 * dt;
            tb.held(k, t0, s_of(t0));
            let w = tb.w;
            let xdot = |t: f64, x: &[[f64; MAX_STATES]; 3]| {
                let f = filters(v(t));
                let mut d = [[0.0; MAX_STATES]; 3];
                for a in 0..3 {
                    for i in 0..f[a].n {
                        d[a][i] = f[a].omega[i] * (w[a] - x[a][i]);
                    }
                }
                d
            };
            for j in 0..sub {
                let t = t0 + j as f64 * hs;
                let add = |x: &[[f64; MAX_STATES]; 3], d: &[[f64; MAX_STATES]; 3], c: f64| {
                    let mut y = *x;
                    for a in 0..3 {
                        for i in 0..MAX_STATES {
                            y[a][i] += c * d[a][i];
                        }
                    }
                    y
                };
                let k1 = xdot(t, &xi);
                let k2 = xdot(t + hs / 2.0, &add(&xi, &k1, hs / 2.0));
                let k3 = xdot(t + hs / 2.0, &add(&xi, &k2, hs / 2.0));
                let k4 = xdot(t + hs, &add(&xi, &k3, hs));
                for a in 0..3 {
                    for i in 0..MAX_STATES {
                        xi[a][i] +=
                            hs / 6.0 * (k1[a][i] + 2.0 * k2[a][i] + 2.0 * k3[a][i] + k4[a][i]);
                    }
                }
            }
            // Compare inside the segment's end (the noise w still in force).
            let t1 = t0 + dt;
            z[ix::V] = v(t1);
            z[AIR_PATH] = s_of(t1);
            let mut dz = SVector::<f64, { crate::sim::NZ }>::zeros();
            let (g, gd) = tb.eval(t1, &z, &mut dz);
            assert_eq!(dz[AIR_PATH], v(t1));
            let f = filters(v(t1));
            let d = xdot(t1, &xi);
            for a in 0..3 {
                let g_ref: f64 = (0..f[a].n).map(|i| f[a].c[i] * xi[a][i]).sum();
                let gd_ref: f64 = (0..f[a].n).map(|i| f[a].c[i] * d[a][i]).sum();
                scale = scale.max(g_ref.abs());
                worst = worst
                    .max((g[a] - g_ref).abs())
                    .max((gd[a] - gd_ref).abs() * dt);
            }
        }
        assert!(scale > 0.1, "{scale}");
        assert!(worst < 1e-9 * scale, "{worst} of {scale}");
    }
}
