//! The continuous-turbulence design envelope of the transport-category rules, 14 CFR /
//! CS 25.341(b) (Amendment 25-141, 2014; Appendix G before it): the von Kármán spectrum
//! with L = 2 500 ft and the limit turbulence intensity U_σ = U_σref · F_g, U_σref from
//! the rule's altitude table (docs/turbulence-von-karman.md "The cs25-design preset").
//!
//! U_σ is a *design* intensity: the rule multiplies it by Ā, the rms load per unit rms
//! gust of a frequency-domain analysis, to get limit loads. Flown in the time domain it is
//! the rms of a very severe encounter (27 m/s at sea level) — for the Beaver at 45 m/s,
//! σ/V ≈ 0.6, beyond the small-perturbation and frozen-field assumptions and most runs
//! leave the envelope. The preset makes the rule's turbulence available, not sensible
//! for every aircraft.

use super::dryden::DrydenParams;
use crate::error::{Error, Result};

const FT: f64 = 0.3048;

/// The rule's scale length, 2 500 ft \[m\].
pub const L_M: f64 = 2500.0 * FT;

/// Top of the rule's table, 60 000 ft \[m\].
pub const H_MAX_M: f64 = 60_000.0 * FT;

/// U_σref [m/s TAS] at altitude `h_m` for speeds between V_B and V_C: 90 ft/s at sea
/// level, linearly to 79 ft/s at 24 000 ft, then 79 ft/s up to 60 000 ft
/// (§25.341(b)(3)(i); at V_D the rule halves it, not modelled here).
pub fn u_sigma_ref_mps(h_m: f64) -> Result<f64> {
    if !(0.0..=H_MAX_M).contains(&h_m) {
        return Err(Error::invalid(
            "operating_point.altitude",
            format!("the cs25-design table covers 0 to 60 000 ft, got {h_m} m"),
        ));
    }
    let h_ft = h_m / FT;
    let u_fps = if h_ft <= 24_000.0 {
        90.0 + (79.0 - 90.0) * h_ft / 24_000.0
    } else {
        79.0
    };
    Ok(u_fps * FT)
}

/// The preset's parameters: σ = U_σref · F_g on every axis (the rule's vertical and
/// lateral intensity; the longitudinal one taken equal, isotropic turbulence), L = 2 500 ft
/// on every axis. F_g, the flight-profile alleviation factor of §25.341(a)(6), depends on
/// the aircraft's weights and maximum operating altitude, which the Beaver (a CS-23
/// aircraft) does not have: F_g = 1, the rule's upper bound (scale with a custom preset).
pub fn params(h_m: f64) -> Result<DrydenParams> {
    let s = u_sigma_ref_mps(h_m)?;
    Ok(DrydenParams {
        sigma_u_mps: s,
        sigma_v_mps: s,
        sigma_w_mps: s,
        l_u_m: L_M,
        l_v_m: L_M,
        l_w_m: L_M,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rule's table: 90 ft/s at sea level, 84.5 at 12 000 ft, 79 at 24 000 ft and
    /// above, to 60 000 ft; outside it refused. Defect tried: the breakpoint at
    /// 15 000 ft (the discrete-gust table's) fails the 12 000 and 24 000 ft values.
    #[test]
    fn u_sigma_ref_follows_the_rule_table() {
        let fps = |h_ft: f64| u_sigma_ref_mps(h_ft * FT).unwrap() / FT;
        for (h, want) in [
            (0.0, 90.0),
            (12_000.0, 84.5),
            (24_000.0, 79.0),
            (40_000.0, 79.0),
            (60_000.0, 79.0),
        ] {
            assert!((fps(h) - want).abs() < 1e-9, "{h} ft: {}", fps(h));
        }
        assert!(u_sigma_ref_mps(-1.0).is_err() && u_sigma_ref_mps(H_MAX_M + 1.0).is_err());
        assert!((L_M - 762.0).abs() < 1e-9);
        let p = params(0.0).unwrap();
        assert_eq!(p.sigma(), [90.0 * FT; 3]);
    }
}
