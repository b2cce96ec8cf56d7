//! Beaver mass, geometry and coefficient data.
//!
//! Sources (docs/design/model.md §2, §4, §5): FDC 1.3.3 `modbuild.m` / `aircraft.dat` (Rauw),
//! cross-checked against the `moby-dock` port that cites LR-556 Table 3 (Tjee & Mulder).

/// Mean aerodynamic chord c̄ \[m\] (docs/design/model.md §2).
pub const CBAR_M: f64 = 1.5875;
/// Wing span b \[m\].
pub const B_M: f64 = 14.63;
/// Wing area S \[m²\].
pub const S_M2: f64 = 23.23;
/// Mass m \[kg\].
pub const MASS_KG: f64 = 2288.231;
/// Roll inertia Ix [kg m²].
pub const IX_KGM2: f64 = 5368.39;
/// Pitch inertia Iy [kg m²].
pub const IY_KGM2: f64 = 6928.93;
/// Yaw inertia Iz [kg m²].
pub const IZ_KGM2: f64 = 11158.75;
/// Product of inertia Jxz [kg m²] (tensor [[Ix,0,−Jxz],\[0,Iy,0\],[−Jxz,0,Iz]]).
pub const JXZ_KGM2: f64 = 117.64;

/// Aerodynamic polynomial coefficients (body axes), FDC / LR-556 set (docs/design/model.md §4).
#[allow(missing_docs)]
pub mod aero {
    pub const CX0: f64 = -0.03554;
    pub const CXA: f64 = 0.002920;
    pub const CXA2: f64 = 5.459;
    pub const CXA3: f64 = -5.162;
    pub const CXQ: f64 = -0.6748;
    pub const CXDR: f64 = 0.03412;
    pub const CXDF: f64 = -0.09447;
    pub const CXADF: f64 = 1.106;

    pub const CY0: f64 = -0.002226;
    pub const CYB: f64 = -0.7678;
    pub const CYP: f64 = -0.1240;
    pub const CYR: f64 = 0.3666;
    pub const CYDA: f64 = -0.02956;
    pub const CYDR: f64 = 0.1158;
    pub const CYDRA: f64 = 0.5238;
    pub const CYBDOT: f64 = -0.1600;

    pub const CZ0: f64 = -0.05504;
    pub const CZA: f64 = -5.578;
    pub const CZA3: f64 = 3.442;
    pub const CZQ: f64 = -2.988;
    pub const CZDE: f64 = -0.3980;
    pub const CZDEB2: f64 = -15.93;
    pub const CZDF: f64 = -1.377;
    pub const CZADF: f64 = -1.261;

    pub const CL0: f64 = 0.0005910;
    pub const CLB: f64 = -0.06180;
    pub const CLP: f64 = -0.5045;
    pub const CLR: f64 = 0.1695;
    pub const CLDA: f64 = -0.09917;
    pub const CLDR: f64 = 0.006934;
    pub const CLDAA: f64 = -0.08269;

    pub const CM0: f64 = 0.09448;
    pub const CMA: f64 = -0.6028;
    pub const CMA2: f64 = -2.140;
    pub const CMQ: f64 = -15.56;
    pub const CMDE: f64 = -1.921;
    pub const CMB2: f64 = 0.6921;
    pub const CMR: f64 = -0.3118;
    pub const CMDF: f64 = 0.4072;

    pub const CN0: f64 = -0.003117;
    pub const CNB: f64 = 0.006719;
    pub const CNB3: f64 = 0.1373;
    pub const CNP: f64 = -0.1585;
    pub const CNR: f64 = -0.1112;
    pub const CNDA: f64 = -0.003872;
    pub const CNDR: f64 = -0.08265;
    pub const CNQ: f64 = 0.1595;
}

/// Engine and slipstream model constants (FDC `Power`/`Engmod` blocks, docs/design/model.md §5).
#[allow(missing_docs)]
pub mod prop {
    /// kW per metric horsepower.
    pub const KW_PER_HP: f64 = 0.7355;
    /// Sea-level density used by the engine model (a constant, not ps0/(R T0)).
    pub const RHO0_KGM3: f64 = 1.225;
    pub const C1: f64 = 0.08696;
    pub const C2: f64 = 191.18;
    pub const CXDPT: f64 = 0.1161;
    pub const CXADPT2: f64 = 0.1453;
    pub const CZDPT: f64 = -0.1563;
    pub const CLA2DPT: f64 = -0.01406;
    pub const CMDPT: f64 = -0.07895;
    pub const CNDPT3: f64 = -0.003026;
}

/// Engine operating envelope used to reject impossible trims.
///
/// The FDC power polynomial gives 453 metric hp at n = 2300 RPM, pz = 36.5 inHg at
/// sea level, i.e. the Pratt & Whitney R-985 take-off rating (450 hp, 2300 RPM,
/// 36.5 inHg); manifold pressures above that cannot be delivered. Below ≈14 inHg the
/// polynomial gives negative (windmilling) power; 10 inHg is taken as closed throttle.
pub mod envelope {
    /// Lowest manifold pressure accepted in a trim \[inHg\].
    pub const PZ_MIN_INHG: f64 = 10.0;
    /// Highest manifold pressure (take-off rating) \[inHg\].
    pub const PZ_MAX_INHG: f64 = 36.5;
    /// Lowest engine speed accepted \[RPM\].
    pub const N_MIN_RPM: f64 = 1000.0;
    /// Highest engine speed (take-off rating) \[RPM\].
    pub const N_MAX_RPM: f64 = 2300.0;
    /// Lower end of the aerodynamic model's validity range [m/s TAS] (modbuild.m).
    pub const V_VALID_MIN_MPS: f64 = 35.0;
    /// Upper end of the aerodynamic model's validity range [m/s TAS].
    pub const V_VALID_MAX_MPS: f64 = 55.0;
}
