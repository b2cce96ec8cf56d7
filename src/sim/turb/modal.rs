//! The von Kármán filters of a run in modal form, evaluated in closed form between noise
//! samples (held or per-step noise) or exactly discretised ([`VonKarman`]).

use crate::numerics::{Lanes, LANES};
use crate::sim::turb::NoiseStream;
use crate::turbulence::von_karman::{ModalFilter, MAX_STATES};
use nalgebra::DMatrix;

/// The von Kármán filters of a run in modal form ([`ModalFilter`]), evaluated in closed
/// form: with the noise w held over a segment from t₀, each state is
/// ξ_i(t₀ + τ) = w + (ξ_i(t₀) − w) e^(−ω_i τ), exact at any τ. Integrating them instead
/// would make an explicit integrator unstable (the fastest pole is ≈ 1 260 V/L).
///
/// Airspeed-varying filters: ω_i(V) = ω_i(V₀)·V/V₀ and c_i(V) = c_i(V₀)·√(V₀/V) (the
/// poles scale with V/L, the gain σ√(L/V) with V^(−1/2)), so ξ̇_i = ω_i(V)(w − ξ_i) has
/// the closed form above in the clock θ = s/V₀ instead of t, s = ∫V dt the distance
/// flown through the air (integrated in z[[`AIR_PATH`]]): exact for any V(t).
pub(in crate::sim) struct VonKarman {
    pub(super) f: [ModalFilter; 3],
    /// States at the start of the segment in force.
    pub(super) xi: [[f64; MAX_STATES]; 3],
    /// The clock at the start of the segment in force: t [s], or s/V₀ [s] (varying).
    pub(super) t0: f64,
    /// The discrete variant: exact samples of the continuous process every noise_dt,
    /// the gust interpolated linearly between them (as the Dryden discrete filter).
    pub(super) disc: Option<VkDiscrete>,
    /// Airspeed-varying coefficients (the clock is the air path).
    pub(super) varying: bool,
    /// The airspeed the filters `f` are made for [m/s].
    pub(in crate::sim) v0: f64,
}

/// In von Kármán runs the Dryden filters' slots z[12..17] are unused; with the
/// airspeed-varying filter z[12] integrates the distance flown through the air,
/// ṡ = V [m] (the filters' clock, [`VonKarman`]).
pub(in crate::sim) const AIR_PATH: usize = 12;

/// Exact discretisation of the von Kármán filters ([`ModalFilter::exact_discrete`]).
pub(super) struct VkDiscrete {
    pub(super) phi: [[f64; MAX_STATES]; 3],
    /// Square roots of the per-sample noise covariances.
    pub(super) s: [DMatrix<f64>; 3],
    /// States at the next sample.
    pub(super) xi_next: [[f64; MAX_STATES]; 3],
    pub(super) dt: f64,
}

impl VkDiscrete {
    /// The states one sample after `xi`, drawing one N(0, 1) per state from each axis
    /// stream.
    /// The innovations η drawn go to `eta` (the rotational gusts' discrete filter
    /// follows them).
    pub(super) fn step(
        &self,
        f: &[ModalFilter; 3],
        xi: &[[f64; MAX_STATES]; 3],
        streams: &mut [NoiseStream; 3],
        eta: &mut [[f64; MAX_STATES]; 3],
    ) -> [[f64; MAX_STATES]; 3] {
        let mut out = [[0.0; MAX_STATES]; 3];
        for a in 0..3 {
            let n = f[a].n;
            for e in eta[a].iter_mut().take(n) {
                *e = streams[a].next();
            }
            for i in 0..n {
                out[a][i] = self.phi[a][i] * xi[a][i]
                    + (0..n).map(|k| self.s[a][(i, k)] * eta[a][k]).sum::<f64>();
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
    pub(super) fn clock(&self, t: f64, air_path_m: f64) -> f64 {
        if self.varying {
            air_path_m / self.v0
        } else {
            t
        }
    }

    /// Gust and gust rate of axis `a` at time `t`, clock `theta`, airspeed `v` (read by
    /// the varying filters only), noise `w` in force.
    #[inline(always)]
    pub(in crate::sim) fn eval(&self, a: usize, t: f64, theta: f64, v: f64, w: f64) -> (f64, f64) {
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

    /// [`VonKarman::eval`] of four runs in SIMD lanes at time `t` (constant filters,
    /// held noise: every lane has these filters and this segment start), lane l of the
    /// states `xi` and of the noise `w` being run l's: per lane the operations of `eval`
    /// in its order (products commuted, which IEEE multiplication allows), the
    /// exponentials — the same in every lane — computed once.
    #[inline(always)]
    pub(in crate::sim) fn eval_lanes<T: Lanes>(
        &self,
        a: usize,
        t: f64,
        w: T,
        xi: &[[f64; LANES]; MAX_STATES],
    ) -> (T, T) {
        debug_assert!(self.disc.is_none() && !self.varying);
        let f = &self.f[a];
        let tau = t - self.t0;
        let (mut g, mut gd) = (T::splat(0.0), T::splat(0.0));
        for i in 0..f.n {
            let d = (T::from(xi[i]) - w) * (-f.omega[i] * tau).exp();
            g = g + (w + d) * f.c[i];
            gd = gd - d * (f.c[i] * f.omega[i]);
        }
        (g, gd)
    }

    /// The modal states at the start of the segment in force, per axis.
    pub(in crate::sim) fn states(&self) -> &[[f64; MAX_STATES]; 3] {
        &self.xi
    }

    /// Advance every state to clock `theta` under the noise `w` in force.
    pub(super) fn advance(&mut self, theta: f64, w: [f64; 3]) {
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

#[cfg(test)]
mod tests {
    use super::super::*;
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
