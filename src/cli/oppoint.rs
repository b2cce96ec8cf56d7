//! Operating-point flags shared by `trim`, `linearize` and `simulate`.

use beaver_mc::sim::OpSettings;
use beaver_mc::trim::TrimSpec;
use clap::Args;

/// Operating point (SI units and radians; engine speed in RPM, manifold pressure in inHg).
#[derive(Debug, Clone, Args)]
pub struct OpPoint {
    /// True airspeed V [m/s] (model valid 35..55 m/s).
    #[arg(long, default_value_t = 45.0, allow_negative_numbers = true)]
    pub speed: f64,
    /// Altitude H [m] (609.6 m = 2000 ft, the CR4520 condition).
    #[arg(long, default_value_t = 609.6, allow_negative_numbers = true)]
    pub altitude: f64,
    /// Flight-path angle γ [rad]; manifold pressure is solved. Default 0 (level).
    #[arg(long, conflicts_with = "pz", allow_negative_numbers = true)]
    pub gamma: Option<f64>,
    /// Manifold pressure pz [inch Hg]; flight-path angle is solved.
    #[arg(long, allow_negative_numbers = true)]
    pub pz: Option<f64>,
    /// Flap deflection δf [rad].
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub flaps: f64,
    /// Engine speed n [RPM].
    #[arg(long, default_value_t = 1800.0, allow_negative_numbers = true)]
    pub rpm: f64,
    /// Heading ψ [rad].
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub heading: f64,
    /// Turn rate ψ̇ [rad/s] for a steady coordinated turn (0 = straight flight).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub turn_rate: f64,
    /// Trim with zero sideslip (β = 0, bank angle φ solved) instead of wings level.
    #[arg(long)]
    pub zero_sideslip: bool,
}

impl OpPoint {
    /// The library's operating-point settings from the flags.
    pub fn settings(&self) -> OpSettings {
        OpSettings {
            speed: self.speed,
            altitude: self.altitude,
            gamma: self.gamma,
            pz: self.pz,
            flaps: self.flaps,
            rpm: self.rpm,
            heading: self.heading,
            turn_rate: self.turn_rate,
            zero_sideslip: self.zero_sideslip,
        }
    }

    /// The trim request of the flags.
    pub fn spec(&self) -> TrimSpec {
        self.settings().spec()
    }
}
