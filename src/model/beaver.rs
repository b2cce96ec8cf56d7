//! The nonlinear FDC Beaver: aerodynamics, engine, forces and equations of motion.
//!
//! Equations are those of FDC 1.3.3 `beaver.mdl` as transcribed in docs/design/model.md §4–§6;
//! each block is cited where it is implemented. `derivatives` allocates nothing and
//! is the hot path of every simulation.

use super::atmosphere::{atmosphere, density_gravity_t, G0_MPS2};
use super::params::{aero::*, prop::*, *};
use super::state::Vec12;
use crate::numerics::{avx_or_portable, F64x4, Real, LANES};

/// How the β̇-dependent side force CYβ̇·β̇·b/(2V) is treated (docs/design/model.md §6.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BetaDotMode {
    /// FDC `xdotcorr`: solve the β̇ row in closed form, do not feed the force into V̇.
    /// Reproduces FDC's stored derivatives.
    #[default]
    Fdc,
    /// Consistent: solve β̇ and also add the resulting side force to V̇ and the load factors.
    Exact,
    /// Drop the CYβ̇ term altogether (as the moby port does).
    None,
}

/// Aerodynamic and propulsive force/moment coefficients (body axes).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Coefficients {
    /// Aerodynamic CX (without propulsion).
    pub cx_a: f64,
    /// Aerodynamic CY (without the CYβ̇ term).
    pub cy_a: f64,
    /// Aerodynamic CZ.
    pub cz_a: f64,
    /// Aerodynamic rolling-moment coefficient Cl.
    pub cl_a: f64,
    /// Aerodynamic pitching-moment coefficient Cm.
    pub cm_a: f64,
    /// Aerodynamic yawing-moment coefficient Cn.
    pub cn_a: f64,
    /// Propulsive CX.
    pub cx_p: f64,
    /// Propulsive CZ.
    pub cz_p: f64,
    /// Propulsive Cl.
    pub cl_p: f64,
    /// Propulsive Cm.
    pub cm_p: f64,
    /// Propulsive Cn.
    pub cn_p: f64,
}

/// Everything the model computes at one (x, u): derivatives and output quantities.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Evaluation {
    /// State derivative dx/dt (FDC order).
    pub xdot: [f64; 12],
    /// Ground-velocity components along the body axes [m/s] (airspeed + wind).
    pub ug_body_mps: f64,
    /// See `ug_body_mps`.
    pub vg_body_mps: f64,
    /// See `ug_body_mps`.
    pub wg_body_mps: f64,
    /// Ground speed magnitude [m/s].
    pub ground_speed_mps: f64,
    /// Flight-path angle γ = asin(Ḣ/V) \[rad\] (FDC `FlpathVar`).
    pub gamma_rad: f64,
    /// Specific aerodynamic+propulsive force along body X in units of g0 (accelerometer).
    pub nx_g: f64,
    /// Same along body Y.
    pub ny_g: f64,
    /// Load factor, positive up: −Z-force/(m g0); 1 in level flight.
    pub nz_g: f64,
    /// Dynamic pressure \[Pa\].
    pub qdyn_pa: f64,
    /// Engine shaft power \[kW\].
    pub power_kw: f64,
    /// Non-dimensional total pressure increase across the propeller.
    pub dpt: f64,
    /// Mach number.
    pub mach: f64,
    /// Air density [kg/m³].
    pub rho_kgm3: f64,
    /// Force/moment coefficients.
    pub coefficients: Coefficients,
}

/// The DHC-2 Beaver (FDC model).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Beaver {
    /// Treatment of the CYβ̇ term.
    pub betadot_mode: BetaDotMode,
}

/// Intermediate results shared by `derivatives` and `evaluate`, for `f64` or lanes.
struct CoreT<T> {
    xdot: [T; 12],
    xa: T,
    ya: T,
    za: T,
    rho: T,
    qdyn: T,
    power_kw: T,
    dpt: T,
    ug: T,
    vg: T,
    wg: T,
    /// cx_a, cy_a, cz_a, cl_a, cm_a, cn_a, cx_p, cz_p, cl_p, cm_p, cn_p.
    c: [T; 11],
}

type Core = CoreT<f64>;

impl Core {
    fn coefficients(&self) -> Coefficients {
        let c = self.c;
        Coefficients {
            cx_a: c[0],
            cy_a: c[1],
            cz_a: c[2],
            cl_a: c[3],
            cm_a: c[4],
            cn_a: c[5],
            cx_p: c[6],
            cz_p: c[7],
            cl_p: c[8],
            cm_p: c[9],
            cn_p: c[10],
        }
    }
}

const GAMMA_I: f64 = IX_KGM2 * IZ_KGM2 - JXZ_KGM2 * JXZ_KGM2;
// Reciprocals computed once: a division costs ~5x a multiplication in the hot path.
const INV_GAMMA_I: f64 = 1.0 / GAMMA_I;
const INV_IY: f64 = 1.0 / IY_KGM2;
const INV_MASS: f64 = 1.0 / MASS_KG;
/// ρ·S·b·CYβ̇/(4m), the xdotcorr coefficient without ρ and cos β.
const XDOTCORR_K: f64 = S_M2 * B_M * CYBDOT / (4.0 * MASS_KG);

/// The lanes of `v` as [`crate::numerics::F64x4Avx`] (for the AVX-compiled evaluations).
#[inline(always)]
fn to_avx(v: &[F64x4; 12]) -> [crate::numerics::F64x4Avx; 12] {
    v.map(|l| crate::numerics::F64x4Avx::from(l.0))
}

impl Beaver {
    /// The model as FDC defines it (β̇ correction in FDC form).
    pub const fn fdc() -> Self {
        Self {
            betadot_mode: BetaDotMode::Fdc,
        }
    }

    /// Shaft power P \[kW\] of the engine (FDC `Power` block, docs/design/model.md §5).
    #[inline(always)]
    pub fn power_kw(n_rpm: f64, pz_inhg: f64, rho_kgm3: f64) -> f64 {
        Self::power_kw_t(n_rpm, pz_inhg, rho_kgm3)
    }

    #[inline(always)]
    fn power_kw_t<T: Real>(n_rpm: T, pz_inhg: T, rho_kgm3: T) -> T {
        (T::splat(-326.5)
            + (pz_inhg + 7.4) * 0.00412 * (n_rpm + 2010.0)
            + (T::splat(408.0) - n_rpm * 0.0965) * (T::splat(1.0) - rho_kgm3 / RHO0_KGM3))
            * KW_PER_HP
    }

    #[inline(always)]
    fn core(&self, x: &Vec12, u: &Vec12, rot: Option<&[f64; 3]>) -> Core {
        let x: &[f64; 12] = x.as_slice().try_into().expect("12 states");
        let u: &[f64; 12] = u.as_slice().try_into().expect("12 inputs");
        self.core_t(x, u, rot)
    }

    /// The model's equations for `f64` or lanes of it. Operands are ordered so that the
    /// IEEE operations are those of the formulas as written in docs/design/model.md, in the same
    /// order, for either type.
    ///
    /// `rot`: the rotational gusts [p_g q_g r_g] (rad/s), the angular velocity of the air
    /// mass (docs/rotational-gusts.md, an extension of FDC, which has no rotational wind
    /// inputs): the aerodynamic model sees the air-relative rates p − p_g, q − q_g,
    /// r − r_g; the kinematics and the inertial terms the body rates. `None` (every FDC
    /// run) leaves the operations exactly those of FDC.
    #[inline(always)]
    fn core_t<T: Real>(&self, x: &[T; 12], u: &[T; 12], rot: Option<&[T; 3]>) -> CoreT<T> {
        let s = T::splat;
        let (v, alpha, beta) = (x[0], x[1], x[2]);
        let (p, q, r) = (x[3], x[4], x[5]);
        let (psi, theta, phi) = (x[6], x[7], x[8]);
        let h = x[11];
        let (de, da, dr, df) = (u[0], u[1], u[2], u[3]);
        let (n, pz) = (u[4], u[5]);
        let (uw, vw, ww) = (u[6], u[7], u[8]);
        let (uwd, vwd, wwd) = (u[9], u[10], u[11]);

        // Atmosph block (docs/design/model.md §3).
        let (rho, g) = density_gravity_t(h);
        let qdyn = rho * 0.5 * v * v;

        // Dimless block: p̂ = pb/2V, q̂ = q c̄/V (full chord), r̂ = rb/2V (docs/design/model.md §4),
        // of the air-relative rates when the air mass rotates.
        let inv_v = s(1.0) / v;
        let (pa, qa, ra) = match rot {
            None => (p, q, r),
            Some(g) => (p - g[0], q - g[1], r - g[2]),
        };
        let ph = pa * B_M * 0.5 * inv_v;
        let qh = qa * CBAR_M * inv_v;
        let rh = ra * B_M * 0.5 * inv_v;

        // Aeromod polynomial (docs/design/model.md §4, FDC AM matrix).
        let a2 = alpha * alpha;
        let a3 = a2 * alpha;
        let b2 = beta * beta;
        let b3 = b2 * beta;
        let cx_a = s(CX0)
            + alpha * CXA
            + a2 * CXA2
            + a3 * CXA3
            + qh * CXQ
            + dr * CXDR
            + df * CXDF
            + alpha * CXADF * df;
        let cy_a =
            s(CY0) + beta * CYB + ph * CYP + rh * CYR + da * CYDA + dr * CYDR + alpha * CYDRA * dr;
        let cz_a = s(CZ0)
            + alpha * CZA
            + a3 * CZA3
            + qh * CZQ
            + de * CZDE
            + de * CZDEB2 * b2
            + df * CZDF
            + alpha * CZADF * df;
        let cl_a =
            s(CL0) + beta * CLB + ph * CLP + rh * CLR + da * CLDA + dr * CLDR + alpha * CLDAA * da;
        let cm_a = s(CM0)
            + alpha * CMA
            + a2 * CMA2
            + qh * CMQ
            + de * CMDE
            + b2 * CMB2
            + rh * CMR
            + df * CMDF;
        let cn_a = s(CN0)
            + beta * CNB
            + b3 * CNB3
            + ph * CNP
            + rh * CNR
            + da * CNDA
            + dr * CNDR
            + qh * CNQ;

        // Power + Engmod blocks (docs/design/model.md §5): dpt = C1 + C2 P/(½ρV³).
        let power_kw = Self::power_kw_t(n, pz, rho);
        let dpt = s(C1) + power_kw * C2 * inv_v / qdyn;
        let dpt2 = dpt * dpt;
        let cx_p = dpt * CXDPT + alpha * CXADPT2 * dpt2;
        let cz_p = dpt * CZDPT;
        let cl_p = a2 * CLA2DPT * dpt;
        let cm_p = dpt * CMDPT;
        let cn_p = dpt2 * CNDPT3 * dpt;

        let qs = qdyn * S_M2;
        let xa = qs * (cx_a + cx_p);
        let ya = qs * cy_a;
        let za = qs * (cz_a + cz_p);
        let l = qs * B_M * (cl_a + cl_p);
        let m_ = qs * CBAR_M * (cm_a + cm_p);
        let nn = qs * B_M * (cn_a + cn_p);

        // α, β, θ, φ together (for one run: on SIMD lanes, the same bits as one by one).
        let [(sa, ca), (sb, cb), (st, ct), (sphi, cphi)] = T::sin_cos4([alpha, beta, theta, phi]);
        let (spsi, cpsi) = psi.sin_cos();

        // Gravity and Fwind (docs/design/model.md §6.1).
        let mg = g * MASS_KG;
        let xgr = -mg * st;
        let ygr = mg * ct * sphi;
        let zgr = mg * ct * cphi;
        let xw = (uwd + q * ww - r * vw) * -MASS_KG;
        let yw = (vwd - p * ww + r * uw) * -MASS_KG;
        let zw = (wwd + p * vw - q * uw) * -MASS_KG;
        let fx = xa + xgr + xw;
        let fy = ya + ygr + yw;
        let fz = za + zgr + zw;

        // Vabdot (docs/design/model.md §6.2).
        let inv_mv = inv_v * INV_MASS;
        // Three reciprocals from one division: 1/cosβ, 1/(1 − ρ S b CYβ̇ cosβ/(4m)) (the
        // xdotcorr denominator, docs/design/model.md §6.3) and 1/cosθ.
        let corr = s(1.0) - rho * XDOTCORR_K * cb;
        let cb_corr = cb * corr;
        let inv_all = s(1.0) / (cb_corr * ct);
        let inv_ct = inv_all * cb_corr;
        let inv_cb_corr = inv_all * ct;
        let inv_cb = inv_cb_corr * corr;
        let inv_corr = inv_cb_corr * cb;
        let mut vdot = (fx * ca * cb + fy * sb + fz * sa * cb) * INV_MASS;
        let alphadot = (-fx * sa + fz * ca) * inv_mv * inv_cb - sb * inv_cb * (p * ca + r * sa) + q;
        let betadot0 = (-fx * ca * sb + fy * cb - fz * sa * sb) * inv_mv + p * sa - r * ca;
        // xdotcorr (docs/design/model.md §6.3): β̇ = β̇0 / (1 − ρ S b CYβ̇ cosβ / (4m)).
        let (betadot, ya) = match self.betadot_mode {
            BetaDotMode::Fdc => (betadot0 * inv_corr, ya),
            BetaDotMode::Exact => {
                let bd = betadot0 * inv_corr;
                let dy = qs * CYBDOT * bd * B_M * 0.5 * inv_v;
                vdot = vdot + dy * sb / MASS_KG;
                (bd, ya + dy)
            }
            BetaDotMode::None => (betadot0, ya),
        };

        // pqrdot (docs/design/model.md §6.2).
        let jxz = JXZ_KGM2;
        let pdot = (l * IZ_KGM2 + nn * jxz + s(jxz * (IX_KGM2 - IY_KGM2 + IZ_KGM2)) * p * q
            - s(IZ_KGM2 * (IZ_KGM2 - IY_KGM2) + jxz * jxz) * q * r)
            * INV_GAMMA_I;
        let qdot = (m_ + s(IZ_KGM2 - IX_KGM2) * p * r - (p * p - r * r) * jxz) * INV_IY;
        let rdot = (l * jxz + nn * IX_KGM2 - s(jxz * (IX_KGM2 - IY_KGM2 + IZ_KGM2)) * q * r
            + s(IX_KGM2 * (IX_KGM2 - IY_KGM2) + jxz * jxz) * p * q)
            * INV_GAMMA_I;

        // Eulerdot.
        let psidot = (q * sphi + r * cphi) * inv_ct;
        let thetadot = q * cphi - r * sphi;
        let phidot = p + psidot * st;

        // xyHdot: navigation with ground speed = airspeed + wind (body axes).
        let ug = v * ca * cb + uw;
        let vg = v * sb + vw;
        let wg = v * sa * cb + ww;
        let vs_wc = vg * sphi + wg * cphi;
        let t1 = ug * ct + vs_wc * st;
        let t2 = vg * cphi - wg * sphi;
        let xedot = t1 * cpsi - t2 * spsi;
        let yedot = t1 * spsi + t2 * cpsi;
        let hdot = ug * st - vs_wc * ct;

        CoreT {
            xdot: [
                vdot, alphadot, betadot, pdot, qdot, rdot, psidot, thetadot, phidot, xedot, yedot,
                hdot,
            ],
            xa,
            ya,
            za,
            rho,
            qdyn,
            power_kw,
            dpt,
            ug,
            vg,
            wg,
            c: [
                cx_a, cy_a, cz_a, cl_a, cm_a, cn_a, cx_p, cz_p, cl_p, cm_p, cn_p,
            ],
        }
    }

    /// dx/dt of four runs at once (one per lane): lane i equals
    /// [`Beaver::derivatives`] of run i bit for bit.
    ///
    /// On x86-64 builds without AVX in the target (the default), the evaluation runs in
    /// an AVX-compiled copy when the CPU has AVX (detected at run time), else on SSE2.
    #[inline(always)]
    pub fn derivatives_lanes(&self, x: &[F64x4; 12], u: &[F64x4; 12]) -> [F64x4; 12] {
        avx_or_portable(
            #[inline(always)]
            || {
                let (x, u) = (to_avx(x), to_avx(u));
                self.core_t(&x, &u, None).xdot.map(|v| F64x4(v.into()))
            },
            #[inline(always)]
            || self.core_t(x, u, None).xdot,
        )
    }

    /// The state derivatives for `f64` or lanes of any [`Real`] type, inlined into the
    /// caller: for integrators compiled for the CPU around the model (the lane batch).
    #[inline(always)]
    pub(crate) fn derivatives_t<T: Real>(&self, x: &[T; 12], u: &[T; 12]) -> [T; 12] {
        self.core_t(x, u, None).xdot
    }

    /// [`Beaver::derivatives_t`] with the rotational gusts `rot` = [p_g q_g r_g] acting
    /// (see [`Beaver::derivatives_rot`]).
    #[inline(always)]
    pub(crate) fn derivatives_rot_t<T: Real>(
        &self,
        x: &[T; 12],
        u: &[T; 12],
        rot: &[T; 3],
    ) -> [T; 12] {
        self.core_t(x, u, Some(rot)).xdot
    }

    /// [nx, ny, nz (g), γ (rad)] of four runs (one per lane): entry i equals
    /// [`Beaver::recorded_outputs`] of run i bit for bit.
    pub fn recorded_outputs_lanes(&self, x: &[F64x4; 12], u: &[F64x4; 12]) -> [[f64; 4]; LANES] {
        avx_or_portable(
            #[inline(always)]
            || Self::lane_outputs(&self.core_t(&to_avx(x), &to_avx(u), None), x),
            #[inline(always)]
            || Self::lane_outputs(&self.core_t(x, u, None), x),
        )
    }

    /// Per lane, [`Beaver::load_factors_gamma`] of a lane-wise core evaluation at x.
    #[inline(always)]
    fn lane_outputs<T: Copy + Into<[f64; LANES]>>(
        c: &CoreT<T>,
        x: &[F64x4; 12],
    ) -> [[f64; 4]; LANES] {
        let (xa, ya, za, hd): ([f64; LANES], [f64; LANES], [f64; LANES], [f64; LANES]) =
            (c.xa.into(), c.ya.into(), c.za.into(), c.xdot[11].into());
        std::array::from_fn(|l| Self::load_factors_gamma_of(xa[l], ya[l], za[l], hd[l], x[0].0[l]))
    }

    /// State derivative dx/dt = f(x, u). Allocation-free; the simulation hot path.
    ///
    /// On x86-64 builds without AVX in the target (the default), evaluated in an
    /// AVX-compiled copy when the CPU has AVX (three-operand VEX forms: 747 instead of
    /// 905 instructions a call, the register copies of two-operand SSE2 gone); the same
    /// IEEE operations, so the same bits.
    #[inline]
    pub fn derivatives(&self, x: &Vec12, u: &Vec12) -> Vec12 {
        avx_or_portable(
            #[inline(always)]
            || Vec12::from(self.core(x, u, None).xdot),
            #[inline(always)]
            || Vec12::from(self.core(x, u, None).xdot),
        )
    }

    /// dx/dt with the rotational gusts `rot_radps` = [p_g q_g r_g] acting: the air
    /// mass's angular velocity, so the aerodynamic model sees p − p_g, q − q_g, r − r_g
    /// (docs/rotational-gusts.md). With `rot_radps` = 0 it equals
    /// [`Beaver::derivatives`] bit for bit (x − 0 = x).
    #[inline]
    pub fn derivatives_rot(&self, x: &Vec12, u: &Vec12, rot_radps: &[f64; 3]) -> Vec12 {
        avx_or_portable(
            #[inline(always)]
            || Vec12::from(self.core(x, u, Some(rot_radps)).xdot),
            #[inline(always)]
            || Vec12::from(self.core(x, u, Some(rot_radps)).xdot),
        )
    }

    /// Load factors and flight-path angle [nx, ny, nz (g), γ (rad)] from the shared
    /// intermediate results.
    #[inline(always)]
    fn load_factors_gamma(c: &Core, v: f64) -> [f64; 4] {
        Self::load_factors_gamma_of(c.xa, c.ya, c.za, c.xdot[11], v)
    }

    /// [nx, ny, nz (g), γ (rad)] from the body forces, ḣ and V.
    #[inline(always)]
    fn load_factors_gamma_of(xa: f64, ya: f64, za: f64, hdot: f64, v: f64) -> [f64; 4] {
        const INV_MG0: f64 = 1.0 / (MASS_KG * G0_MPS2);
        [
            xa * INV_MG0,
            ya * INV_MG0,
            -za * INV_MG0,
            crate::numerics::trig::asin((hdot / v).clamp(-1.0, 1.0)),
        ]
    }

    /// [nx, ny, nz (g), γ (rad)] only: what a run records besides states and inputs
    /// (cheaper than [`Beaver::evaluate`], which also computes the full atmosphere).
    pub fn recorded_outputs(&self, x: &Vec12, u: &Vec12) -> [f64; 4] {
        avx_or_portable(
            #[inline(always)]
            || Self::load_factors_gamma(&self.core(x, u, None), x[0]),
            #[inline(always)]
            || Self::load_factors_gamma(&self.core(x, u, None), x[0]),
        )
    }

    /// [`Beaver::recorded_outputs`] with the rotational gusts `rot_radps` acting (the
    /// aerodynamic forces, so the load factors, see the air-relative rates).
    pub fn recorded_outputs_rot(&self, x: &Vec12, u: &Vec12, rot_radps: &[f64; 3]) -> [f64; 4] {
        avx_or_portable(
            #[inline(always)]
            || Self::load_factors_gamma(&self.core(x, u, Some(rot_radps)), x[0]),
            #[inline(always)]
            || Self::load_factors_gamma(&self.core(x, u, Some(rot_radps)), x[0]),
        )
    }

    /// Derivatives plus all output quantities (ground speed, γ, load factors, power …).
    pub fn evaluate(&self, x: &Vec12, u: &Vec12) -> Evaluation {
        self.evaluate_rot(x, u, &[0.0; 3])
    }

    /// [`Beaver::evaluate`] with the rotational gusts `rot_radps` = [p_g q_g r_g]
    /// acting (see [`Beaver::derivatives_rot`]).
    pub fn evaluate_rot(&self, x: &Vec12, u: &Vec12, rot_radps: &[f64; 3]) -> Evaluation {
        let c = self.core(x, u, Some(rot_radps));
        let atm = atmosphere(x[11]);
        let v = x[0];
        let [nx_g, ny_g, nz_g, gamma_rad] = Self::load_factors_gamma(&c, v);
        Evaluation {
            xdot: c.xdot,
            ug_body_mps: c.ug,
            vg_body_mps: c.vg,
            wg_body_mps: c.wg,
            ground_speed_mps: (c.ug * c.ug + c.vg * c.vg + c.wg * c.wg).sqrt(),
            gamma_rad,
            nx_g,
            ny_g,
            nz_g,
            qdyn_pa: c.qdyn,
            power_kw: c.power_kw,
            dpt: c.dpt,
            mach: v / atm.a_mps,
            rho_kgm3: c.rho,
            coefficients: c.coefficients(),
        }
    }
}

#[cfg(test)]
mod lane_tests {
    use super::*;

    /// Four runs in SIMD lanes give exactly the scalar derivatives of each run, also when
    /// some lane's angle is outside the polynomial kernels' domain; the AVX-compiled and
    /// the portable forms of each agree bit for bit.
    #[test]
    fn lanes_equal_scalar_bit_for_bit() {
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for trial in 0..200 {
            let mut xs = [Vec12::zeros(); LANES];
            let mut us = [Vec12::zeros(); LANES];
            for l in 0..LANES {
                let big = if trial % 3 == 0 && l == 2 { 4.0 } else { 0.6 };
                xs[l] = Vec12::from([
                    45.0 + 10.0 * rnd(),
                    0.3 * rnd(),
                    0.3 * rnd(),
                    rnd(),
                    rnd(),
                    rnd(),
                    big * 2.0 * rnd(),
                    0.6 * rnd(),
                    big * rnd(),
                    100.0 * rnd(),
                    100.0 * rnd(),
                    1000.0 + 500.0 * rnd(),
                ]);
                us[l] = Vec12::from([
                    0.1 * rnd(),
                    0.1 * rnd(),
                    0.1 * rnd(),
                    0.1 * (rnd() + 0.5),
                    1800.0 + 200.0 * rnd(),
                    25.0 + 5.0 * rnd(),
                    rnd(),
                    rnd(),
                    rnd(),
                    rnd(),
                    rnd(),
                    rnd(),
                ]);
            }
            let lane = |v: &[Vec12; LANES], i: usize| F64x4([v[0][i], v[1][i], v[2][i], v[3][i]]);
            let xl: [F64x4; 12] = std::array::from_fn(|i| lane(&xs, i));
            let ul: [F64x4; 12] = std::array::from_fn(|i| lane(&us, i));
            for mode in [BetaDotMode::Fdc, BetaDotMode::Exact, BetaDotMode::None] {
                let m = Beaver { betadot_mode: mode };
                // The dispatched evaluation (AVX where the CPU has it) and the portable one.
                let d = m.derivatives_lanes(&xl, &ul);
                let d_portable = m.core_t(&xl, &ul, None).xdot;
                let o = m.recorded_outputs_lanes(&xl, &ul);
                for l in 0..LANES {
                    // The dispatched scalar evaluation (AVX-compiled where the CPU has
                    // it) and the portable scalar one, inlined here (SSE2).
                    let s = m.derivatives(&xs[l], &us[l]);
                    let s_portable = m.core(&xs[l], &us[l], None);
                    for i in 0..12 {
                        assert_eq!(s[i].to_bits(), s_portable.xdot[i].to_bits(), "scalar");
                        assert_eq!(
                            d[i].0[l].to_bits(),
                            s[i].to_bits(),
                            "trial {trial} lane {l} row {i}"
                        );
                        assert_eq!(d_portable[i].0[l].to_bits(), s[i].to_bits());
                    }
                    let so = m.recorded_outputs(&xs[l], &us[l]);
                    let so_portable = Beaver::load_factors_gamma(&s_portable, xs[l][0]);
                    for i in 0..4 {
                        assert_eq!(o[l][i].to_bits(), so[i].to_bits(), "output {i}");
                        assert_eq!(so[i].to_bits(), so_portable[i].to_bits(), "scalar {i}");
                    }
                }
            }
        }
    }

    /// The rotational gusts enter as the air mass's angular velocity: with zero gusts
    /// the evaluation is FDC's bit for bit (x − 0 = x); a body rate and an equal gust
    /// rate cancel in the aerodynamics (same coefficients to round-off of p + δ − δ)
    /// while the kinematic and inertial terms keep the body rate. Defect tried: q_g
    /// added instead of subtracted in q̂ (the coefficients then differ by 2δ·CZq…).
    #[test]
    fn rotational_gusts_are_air_mass_rotation() {
        use crate::model::state::ix;
        let m = Beaver::fdc();
        let x = Vec12::from([
            45.0, 0.05, 0.02, 0.03, -0.02, 0.01, 0.1, 0.04, 0.05, 0.0, 0.0, 2000.0,
        ]);
        let u = Vec12::from([
            -0.05, 0.01, 0.0, 0.0, 1800.0, 20.0, 0.5, -0.3, 0.2, 0.1, 0.0, -0.1,
        ]);
        let d0 = m.derivatives(&x, &u);
        let dz = m.derivatives_rot(&x, &u, &[0.0; 3]);
        for i in 0..12 {
            assert_eq!(d0[i].to_bits(), dz[i].to_bits());
        }
        assert_eq!(
            m.recorded_outputs(&x, &u),
            m.recorded_outputs_rot(&x, &u, &[0.0; 3])
        );
        let g = [0.011, -0.007, 0.004];
        let mut xs = x;
        for k in 0..3 {
            xs[ix::P + k] += g[k];
        }
        let aero = |c: Coefficients| [c.cx_a, c.cy_a, c.cz_a, c.cl_a, c.cm_a, c.cn_a];
        let shifted = aero(m.evaluate_rot(&xs, &u, &g).coefficients);
        let plain = aero(m.evaluate(&x, &u).coefficients);
        for (a, b) in shifted.iter().zip(plain.iter()) {
            assert!((a - b).abs() <= 1e-14 * (1.0 + b.abs()), "{a} vs {b}");
        }
        // The gust alone changes the aerodynamics but not the kinematics.
        let with = m.derivatives_rot(&x, &u, &g);
        assert_ne!(with[ix::Q], d0[ix::Q]);
        for i in [ix::PSI, ix::THETA, ix::PHI] {
            assert_eq!(
                with[i].to_bits(),
                d0[i].to_bits(),
                "Euler rates use body rates"
            );
        }
    }
}
