//! FDC state and input vectors as named structs (docs/design/model.md §1).

use nalgebra::SVector;

/// 12-vector in FDC order.
pub type Vec12 = SVector<f64, 12>;

/// Indices into the state vector x = [V α β p q r ψ θ φ xe ye H].
#[allow(missing_docs)]
pub mod ix {
    pub const V: usize = 0;
    pub const ALPHA: usize = 1;
    pub const BETA: usize = 2;
    pub const P: usize = 3;
    pub const Q: usize = 4;
    pub const R: usize = 5;
    pub const PSI: usize = 6;
    pub const THETA: usize = 7;
    pub const PHI: usize = 8;
    pub const XE: usize = 9;
    pub const YE: usize = 10;
    pub const H: usize = 11;
}

/// Indices into the input vector u = [δe δa δr δf n pz uw vw ww u̇w v̇w ẇw].
#[allow(missing_docs)]
pub mod iu {
    pub const DE: usize = 0;
    pub const DA: usize = 1;
    pub const DR: usize = 2;
    pub const DF: usize = 3;
    pub const N: usize = 4;
    pub const PZ: usize = 5;
    pub const UW: usize = 6;
    pub const VW: usize = 7;
    pub const WW: usize = 8;
    pub const UWDOT: usize = 9;
    pub const VWDOT: usize = 10;
    pub const WWDOT: usize = 11;
}

/// State names with units, FDC order (also the Parquet column names).
pub const STATE_NAMES: [&str; 12] = [
    "V_mps",
    "alpha_rad",
    "beta_rad",
    "p_radps",
    "q_radps",
    "r_radps",
    "psi_rad",
    "theta_rad",
    "phi_rad",
    "xe_m",
    "ye_m",
    "H_m",
];

/// Input names with units, FDC order.
pub const INPUT_NAMES: [&str; 12] = [
    "de_rad",
    "da_rad",
    "dr_rad",
    "df_rad",
    "n_rpm",
    "pz_inhg",
    "uw_mps",
    "vw_mps",
    "ww_mps",
    "uwdot_mps2",
    "vwdot_mps2",
    "wwdot_mps2",
];

/// Aircraft state (FDC order and units).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct State {
    /// True airspeed V [m/s].
    pub v_mps: f64,
    /// Angle of attack α (air-relative) \[rad\].
    pub alpha_rad: f64,
    /// Sideslip angle β (air-relative) \[rad\].
    pub beta_rad: f64,
    /// Roll rate p [rad/s].
    pub p_radps: f64,
    /// Pitch rate q [rad/s].
    pub q_radps: f64,
    /// Yaw rate r [rad/s].
    pub r_radps: f64,
    /// Heading ψ \[rad\].
    pub psi_rad: f64,
    /// Pitch attitude θ \[rad\].
    pub theta_rad: f64,
    /// Bank angle φ \[rad\].
    pub phi_rad: f64,
    /// North position xe \[m\].
    pub xe_m: f64,
    /// East position ye \[m\].
    pub ye_m: f64,
    /// Altitude H \[m\].
    pub h_m: f64,
}

impl State {
    /// As an FDC-ordered vector.
    pub fn to_vector(&self) -> Vec12 {
        Vec12::from([
            self.v_mps,
            self.alpha_rad,
            self.beta_rad,
            self.p_radps,
            self.q_radps,
            self.r_radps,
            self.psi_rad,
            self.theta_rad,
            self.phi_rad,
            self.xe_m,
            self.ye_m,
            self.h_m,
        ])
    }
    /// From an FDC-ordered vector.
    pub fn from_vector(x: &Vec12) -> Self {
        Self {
            v_mps: x[0],
            alpha_rad: x[1],
            beta_rad: x[2],
            p_radps: x[3],
            q_radps: x[4],
            r_radps: x[5],
            psi_rad: x[6],
            theta_rad: x[7],
            phi_rad: x[8],
            xe_m: x[9],
            ye_m: x[10],
            h_m: x[11],
        }
    }
}

/// Model input (FDC order and units).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Input {
    /// Elevator deflection δe \[rad\].
    pub de_rad: f64,
    /// Aileron deflection δa \[rad\].
    pub da_rad: f64,
    /// Rudder deflection δr \[rad\].
    pub dr_rad: f64,
    /// Flap deflection δf \[rad\].
    pub df_rad: f64,
    /// Engine speed n \[RPM\].
    pub n_rpm: f64,
    /// Manifold pressure pz [inch Hg].
    pub pz_inhg: f64,
    /// Wind velocity along body X [m/s].
    pub uw_mps: f64,
    /// Wind velocity along body Y [m/s].
    pub vw_mps: f64,
    /// Wind velocity along body Z [m/s].
    pub ww_mps: f64,
    /// Time derivative of uw [m/s²].
    pub uwdot_mps2: f64,
    /// Time derivative of vw [m/s²].
    pub vwdot_mps2: f64,
    /// Time derivative of ww [m/s²].
    pub wwdot_mps2: f64,
}

impl Input {
    /// As an FDC-ordered vector.
    pub fn to_vector(&self) -> Vec12 {
        Vec12::from([
            self.de_rad,
            self.da_rad,
            self.dr_rad,
            self.df_rad,
            self.n_rpm,
            self.pz_inhg,
            self.uw_mps,
            self.vw_mps,
            self.ww_mps,
            self.uwdot_mps2,
            self.vwdot_mps2,
            self.wwdot_mps2,
        ])
    }
    /// From an FDC-ordered vector.
    pub fn from_vector(u: &Vec12) -> Self {
        Self {
            de_rad: u[0],
            da_rad: u[1],
            dr_rad: u[2],
            df_rad: u[3],
            n_rpm: u[4],
            pz_inhg: u[5],
            uw_mps: u[6],
            vw_mps: u[7],
            ww_mps: u[8],
            uwdot_mps2: u[9],
            vwdot_mps2: u[10],
            wwdot_mps2: u[11],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn round_trip() {
        let x = Vec12::from_fn(|i, _| i as f64 + 0.5);
        assert_eq!(State::from_vector(&x).to_vector(), x);
        assert_eq!(Input::from_vector(&x).to_vector(), x);
        assert_eq!(State::from_vector(&x).h_m, 11.5);
        assert_eq!(Input::from_vector(&x).wwdot_mps2, 11.5);
    }
}
