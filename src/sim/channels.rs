//! The recorded channels as one typed table — name, unit, kind, meaning — from which
//! every channel list and Parquet column name of the crate is made
//! (docs/dataset.md lists them; docs/design/architecture.md "Contracts").

/// What a channel is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ChannelKind {
    /// The time axis.
    Time,
    /// An aircraft state (FDC order).
    State,
    /// A control or engine input (FDC order).
    Control,
    /// A wind input of the model: turbulence plus discrete gusts, and their rates.
    WindInput,
    /// A Dryden gust velocity (the turbulence alone).
    Gust,
    /// The rate of a Dryden gust velocity.
    GustRate,
    /// The white noise in force at a filter's input.
    Noise,
    /// A derived output of the model (load factors, flight-path angle).
    Output,
    /// A rotational gust (the air mass's angular velocity; zero in runs without them).
    RotationalGust,
}

/// One recorded channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Channel {
    /// Column name, `<symbol>_<unit>` (`V_mps`, `alpha_rad`, …).
    pub name: &'static str,
    /// Unit, as written in documents (`m/s`, `rad`, …).
    pub unit: &'static str,
    /// What it is.
    pub kind: ChannelKind,
    /// What it means, in a few words.
    pub description: &'static str,
}

const fn ch(
    name: &'static str,
    unit: &'static str,
    kind: ChannelKind,
    description: &'static str,
) -> Channel {
    Channel {
        name,
        unit,
        kind,
        description,
    }
}

/// Number of recorded channels.
pub const N_CHANNELS: usize = 41;

/// Every recorded channel, in column order: time, the 12 states, the 12 inputs
/// (controls, engine, wind), the gusts and their rates, the noise, the outputs, the
/// rotational gusts (last, so the columns before them keep their places; datasets carry
/// them only where a cell has them).
pub const CHANNEL_TABLE: [Channel; N_CHANNELS] = [
    ch("time_s", "s", ChannelKind::Time, "simulated time"),
    ch("V_mps", "m/s", ChannelKind::State, "true airspeed"),
    ch("alpha_rad", "rad", ChannelKind::State, "angle of attack"),
    ch("beta_rad", "rad", ChannelKind::State, "sideslip angle"),
    ch("p_radps", "rad/s", ChannelKind::State, "roll rate"),
    ch("q_radps", "rad/s", ChannelKind::State, "pitch rate"),
    ch("r_radps", "rad/s", ChannelKind::State, "yaw rate"),
    ch("psi_rad", "rad", ChannelKind::State, "heading"),
    ch("theta_rad", "rad", ChannelKind::State, "pitch angle"),
    ch("phi_rad", "rad", ChannelKind::State, "roll angle"),
    ch("xe_m", "m", ChannelKind::State, "north position"),
    ch("ye_m", "m", ChannelKind::State, "east position"),
    ch("H_m", "m", ChannelKind::State, "altitude"),
    ch("de_rad", "rad", ChannelKind::Control, "elevator deflection"),
    ch("da_rad", "rad", ChannelKind::Control, "aileron deflection"),
    ch("dr_rad", "rad", ChannelKind::Control, "rudder deflection"),
    ch("df_rad", "rad", ChannelKind::Control, "flap deflection"),
    ch("n_rpm", "RPM", ChannelKind::Control, "engine speed"),
    ch("pz_inhg", "inHg", ChannelKind::Control, "manifold pressure"),
    ch("uw_mps", "m/s", ChannelKind::WindInput, "wind velocity along body x (turbulence + discrete gusts)"),
    ch("vw_mps", "m/s", ChannelKind::WindInput, "wind velocity along body y"),
    ch("ww_mps", "m/s", ChannelKind::WindInput, "wind velocity along body z"),
    ch("uwdot_mps2", "m/s^2", ChannelKind::WindInput, "rate of uw"),
    ch("vwdot_mps2", "m/s^2", ChannelKind::WindInput, "rate of vw"),
    ch("wwdot_mps2", "m/s^2", ChannelKind::WindInput, "rate of ww"),
    ch("ug_mps", "m/s", ChannelKind::Gust, "Dryden gust velocity, body x"),
    ch("vg_mps", "m/s", ChannelKind::Gust, "Dryden gust velocity, body y"),
    ch("wg_mps", "m/s", ChannelKind::Gust, "Dryden gust velocity, body z"),
    ch("ugdot_mps2", "m/s^2", ChannelKind::GustRate, "rate of ug"),
    ch("vgdot_mps2", "m/s^2", ChannelKind::GustRate, "rate of vg"),
    ch("wgdot_mps2", "m/s^2", ChannelKind::GustRate, "rate of wg"),
    ch("noise_u", "1/sqrt(s)", ChannelKind::Noise, "white noise in force at the u filter's input (held: variance 1/noise_dt; per-step: N(0,1), dimensionless)"),
    ch("noise_v", "1/sqrt(s)", ChannelKind::Noise, "white noise in force at the v filter's input"),
    ch("noise_w", "1/sqrt(s)", ChannelKind::Noise, "white noise in force at the w filter's input"),
    ch("nx_g", "g", ChannelKind::Output, "load factor along body x"),
    ch("ny_g", "g", ChannelKind::Output, "load factor along body y"),
    ch("nz_g", "g", ChannelKind::Output, "load factor along body z"),
    ch("gamma_rad", "rad", ChannelKind::Output, "flight-path angle"),
    ch("pg_radps", "rad/s", ChannelKind::RotationalGust, "rotational gust p_g (air-mass roll rate; the aerodynamics see p - p_g)"),
    ch("qg_radps", "rad/s", ChannelKind::RotationalGust, "rotational gust q_g (air-mass pitch rate, -dw_g/dx)"),
    ch("rg_radps", "rad/s", ChannelKind::RotationalGust, "rotational gust r_g (air-mass yaw rate, dv_g/dx)"),
];

/// The names of [`CHANNEL_TABLE`], in column order.
pub const CHANNELS: [&str; N_CHANNELS] = {
    let mut out = [""; N_CHANNELS];
    let mut i = 0;
    while i < N_CHANNELS {
        out[i] = CHANNEL_TABLE[i].name;
        i += 1;
    }
    out
};

/// The names of the channels of one kind, in column order.
const fn of_kind<const K: usize>(kind: ChannelKind) -> [&'static str; K] {
    let mut out = [""; K];
    let (mut i, mut k) = (0, 0);
    while i < N_CHANNELS {
        if CHANNEL_TABLE[i].kind as u8 == kind as u8 {
            out[k] = CHANNEL_TABLE[i].name;
            k += 1;
        }
        i += 1;
    }
    assert!(k == K, "channel kind count");
    out
}

/// The Dryden gust velocities u, v, w (the channels the turbulence theory judges).
pub const GUST_CHANNELS: [&str; 3] = of_kind::<3>(ChannelKind::Gust);

/// Channels before the rotational gusts: what a run without them writes.
pub const N_BASE_CHANNELS: usize = 38;

/// The channels a run or a campaign writes: without the rotational gusts unless it has
/// them (so datasets without them are those of before them, column for column).
pub fn written_channels(rotational: bool) -> &'static [&'static str] {
    if rotational {
        &CHANNELS
    } else {
        &CHANNELS[..N_BASE_CHANNELS]
    }
}

/// The rotational gusts p_g, q_g, r_g (judged against their theory where a cell has them).
pub const ROT_CHANNELS: [&str; 3] = of_kind::<3>(ChannelKind::RotationalGust);

/// Channels with a start-up mean square: the gusts u, v, w, then the rotational gusts
/// p, q, r (kept only in campaigns that have them, NaN in cells without them).
pub const STARTUP_CHANNELS: [&str; 6] = [
    GUST_CHANNELS[0],
    GUST_CHANNELS[1],
    GUST_CHANNELS[2],
    ROT_CHANNELS[0],
    ROT_CHANNELS[1],
    ROT_CHANNELS[2],
];

/// Column index of a channel.
pub fn channel_index(name: &str) -> Option<usize> {
    CHANNELS.iter().position(|c| *c == name)
}

/// The channel called `name`.
pub fn channel(name: &str) -> Option<&'static Channel> {
    CHANNEL_TABLE.iter().find(|c| c.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// CHANNELS spells the state and control names of the model exactly.
    #[test]
    fn channel_names_agree_with_the_model() {
        assert_eq!(&CHANNELS[1..13], &crate::model::STATE_NAMES[..]);
        assert_eq!(&CHANNELS[13..19], &crate::model::INPUT_NAMES[..6]);
        assert_eq!(&CHANNELS[19..25], &crate::model::INPUT_NAMES[6..]);
        assert_eq!(GUST_CHANNELS, ["ug_mps", "vg_mps", "wg_mps"]);
    }

    /// Every name ends in its unit's suffix (the `<symbol>_<unit>` convention).
    #[test]
    fn channel_names_carry_their_units() {
        for c in CHANNEL_TABLE {
            let suffix = match c.unit {
                "s" => "_s",
                "m/s" => "_mps",
                "rad" => "_rad",
                "rad/s" => "_radps",
                "m" => "_m",
                "RPM" => "_rpm",
                "inHg" => "_inhg",
                "m/s^2" => "_mps2",
                "g" => "_g",
                _ => "",
            };
            assert!(c.name.ends_with(suffix), "{} in {}", c.name, c.unit);
        }
        let mut names = CHANNELS.to_vec();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), N_CHANNELS, "unique names");
    }
}
