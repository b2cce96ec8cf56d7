//! The turbulence coupling of a run: the three Dryden filters (continuous, in the
//! integrated state z[12..17], or exactly discretised outside it), their noise streams
//! and initial state, and how the noise of each mode is fed to them
//! (module [`super`] says how noise meets the integrator). The von Kármán filters are
//! evaluated in closed form between noise samples (held or per-step) instead, or
//! discretised exactly ([`VonKarman`], file `modal.rs`). The rotational gusts
//! ([`Rotational`], file `rot.rs`) are three more continuous states, z[17..20], in runs
//! that have them — or, with the discrete filter, exact samples outside the integrator.

mod modal;
mod rot;

use crate::turbulence::von_karman::{sqrt_psd, ModalFilter, MAX_STATES};
use modal::VkDiscrete;
pub(super) use modal::VonKarman;
pub(super) use modal::AIR_PATH;
use nalgebra::DMatrix;
use rot::{RotDiscrete, Rotational};

use super::ix;
use super::spec::{FilterStart, FilterVariant, NoiseMode, TurbulenceSpec};
use crate::model::params::B_M;
use crate::turbulence::dryden::{
    coeffs_u, coeffs_vw, stationary_u, stationary_vw, Coeffs, Discrete2,
};
use crate::turbulence::generators::Recursion;
use crate::turbulence::per_step::{cholesky2, sample_variance, stationary_covariance, Predictor};
use crate::turbulence::rotational::RotCoeffs;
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
    /// Discrete filters: the innovations η of the last sample drawn, per axis (the
    /// rotational gusts' samples follow them).
    eta: [[f64; MAX_STATES]; 3],
}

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
        // The discrete filter's translational innovations S η of v and w, which the
        // rotational samples follow.
        let innovations = match (&disc, vk.as_ref().and_then(|vk| vk.disc.as_ref())) {
            (Some(d), _) => {
                Some([1, 2].map(|a| DMatrix::from_fn(2, 2, |i, j| d[a].chol_q[(i, j)])))
            }
            (None, Some(d)) => Some([d.s[1].clone(), d.s[2].clone()]),
            (None, None) => None,
        };
        let rot = spec.rotational.then(|| Rotational {
            c0: RotCoeffs::new(p, v0, B_M),
            stream: NoiseStream::new(seed, replicate, Stream::TurbP),
            w_p: 0.0,
            disc: innovations
                .map(|[s_v, s_w]| RotDiscrete::new(spec, v0, &s_v, &s_w, seed, replicate)),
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
            eta: [[0.0; MAX_STATES]; 3],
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
                let next = d.step(&vk.f, &vk.xi, &mut self.streams, &mut self.eta);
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
            self.eta[a][..2].copy_from_slice(eta.as_slice());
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
                self.rot_held(t);
            }
            self.t_k = t;
        } else {
            if let Some(vk) = self.vk.as_mut() {
                if let Some(d) = vk.disc.as_ref() {
                    vk.t0 = t;
                    if k > 0 {
                        vk.xi = d.xi_next;
                        let next = d.step(&vk.f, &vk.xi, &mut self.streams, &mut self.eta);
                        vk.disc.as_mut().expect("discrete").xi_next = next;
                        self.rot_held(t);
                    }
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

    /// The von Kármán filters with their states, when the run has constant ones
    /// (neither airspeed-varying nor discrete): what the adaptive lanes evaluate per
    /// lane ([`super::batch`]).
    pub(in crate::sim) fn vk_constant(&self) -> Option<&VonKarman> {
        let vk = self.vk.as_ref()?;
        (vk.disc.is_none() && !vk.varying).then_some(vk)
    }

    /// [`Turb::vk_constant`] driven by held noise: what the fixed-step lanes evaluate
    /// together, the exponentials shared ([`super::batch`]).
    pub(in crate::sim) fn vk_held_constant(&self) -> Option<&VonKarman> {
        self.vk_constant()
            .filter(|_| self.spec.noise == NoiseMode::Held)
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

/// The continuous Dryden filters with coefficients `c` (u, v, w), white noise `w` in
/// force and states `x` = z[12..17] (u: x; v, w: x1, x2): state derivatives, gust
/// velocities and gust rates — for one run (`f64`) or runs in lanes.
#[inline(always)]
pub(super) fn continuous_filters<T: crate::numerics::Real>(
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
