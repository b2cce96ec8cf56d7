//! The controller as a user writes it (the `[controller]` section of a campaign, the
//! file of `simulate --controller`): loops — the general state-space form or the
//! classic loops by name — and the actuators.

use std::collections::BTreeMap;

/// A controller: its loops (summed where they drive the same input) and the actuators
/// of the inputs they drive.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// The loops, in order (their states are numbered in this order).
    #[serde(rename = "loop", default)]
    pub loops: Vec<LoopSpec>,
    /// Actuators by input name (`de_rad`, …): limits and lag. An input without one
    /// takes the controller's command as it is.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub actuator: BTreeMap<String, ActuatorSpec>,
}

/// An actuator: position and rate limits and a first-order lag.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSpec {
    /// Lowest total input (trim + command), in the input's unit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    /// Highest total input, in the input's unit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
    /// Largest |rate| of the lag's state, in the input's unit per second (needs `lag_s`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate: Option<f64>,
    /// Time constant of the first-order lag \[s\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lag_s: Option<f64>,
}

/// Where a loop's error is formed from: e = r − Δy (`error`) or e = Δy (`measurement`,
/// the reference unused).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Feedback {
    /// e = r − Δy.
    #[default]
    Error,
    /// e = Δy.
    Measurement,
}

/// Shape of a reference signal (as the open-loop inputs').
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RefShape {
    /// `amplitude` for start ≤ t < start + duration.
    Block,
    /// `amplitude`·clamp((t − start)/duration, 0, 1).
    Ramp,
}

/// A reference, as a deviation from the trim value of its channel: a constant, or a
/// constant plus a block or a ramp.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(untagged)]
pub enum Reference {
    /// A constant deviation.
    Constant(f64),
    /// A constant plus a signal.
    Signal(RefSignal),
}

impl Default for Reference {
    fn default() -> Self {
        Reference::Constant(0.0)
    }
}

/// A reference signal (see [`Reference`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RefSignal {
    /// The constant part.
    #[serde(default)]
    pub value: f64,
    /// Block or ramp.
    pub shape: RefShape,
    /// Amplitude (the channel's unit).
    pub amplitude: f64,
    /// Start \[s\].
    pub start_s: f64,
    /// Duration \[s\].
    pub duration_s: f64,
}

impl Reference {
    /// The value at `t` (a block right-continuous at its edges).
    #[inline]
    pub fn value(&self, t: f64) -> f64 {
        match self {
            Reference::Constant(c) => *c,
            Reference::Signal(s) => match s.shape {
                RefShape::Block => {
                    if t >= s.start_s && t < s.start_s + s.duration_s {
                        s.value + s.amplitude
                    } else {
                        s.value
                    }
                }
                RefShape::Ramp => {
                    s.value + s.amplitude * ((t - s.start_s) / s.duration_s).clamp(0.0, 1.0)
                }
            },
        }
    }

    /// Is it a block (evaluated, as the open-loop blocks, at the segment's midpoint)?
    pub fn is_block(&self) -> bool {
        matches!(self, Reference::Signal(s) if s.shape == RefShape::Block)
    }

    /// The times where it or its slope jumps (none for a constant).
    pub fn events(&self) -> Vec<f64> {
        match self {
            Reference::Constant(_) => vec![],
            Reference::Signal(s) => vec![s.start_s, s.start_s + s.duration_s],
        }
    }
}

/// One loop: the general form, or a classic loop by name with its gains (each a key,
/// so that a grid can sweep it). Signs: positive gains stabilise the Beaver (a nose-up
/// error gives trailing-edge-up elevator, as Cm_δe < 0; likewise aileron and rudder).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum LoopSpec {
    /// ẋc = A xc + B e, uc = C xc + D e, e = r − Δy (or Δy): matrices as lists of rows.
    StateSpace {
        /// Measured channels y (recorded states: `theta_rad`, `q_radps`, `H_m`, …).
        measured: Vec<String>,
        /// Driven inputs u (`de_rad`, `da_rad`, `dr_rad`, `df_rad`, `n_rpm`, `pz_inhg`).
        inputs: Vec<String>,
        /// e = r − Δy (default) or Δy.
        #[serde(default)]
        feedback: Feedback,
        /// A (n × n; none for n = 0).
        #[serde(default)]
        a: Vec<Vec<f64>>,
        /// B (n × m).
        #[serde(default)]
        b: Vec<Vec<f64>>,
        /// C (k × n).
        #[serde(default)]
        c: Vec<Vec<f64>>,
        /// D (k × m).
        d: Vec<Vec<f64>>,
        /// References, one per measured channel (none: all zero).
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        reference: Vec<Reference>,
    },
    /// Pitch-attitude hold: δe = −k_theta eθ − k_q e_q − k_i_theta ∫eθ.
    PitchHold {
        /// \[rad/rad\].
        k_theta: f64,
        /// \[rad/(rad/s)\].
        k_q: f64,
        /// Integral gain \[1/s\] (0: no integrator state).
        #[serde(default)]
        k_i_theta: f64,
        /// θ reference (deviation from the trim) \[rad\].
        #[serde(default)]
        theta_ref: Reference,
    },
    /// Altitude hold around the pitch loop: θ_ref = k_h e_H + k_i_h ∫e_H.
    AltitudeHold {
        /// \[rad/m\].
        k_h: f64,
        /// \[rad/(m s)\] (0: no integrator state).
        #[serde(default)]
        k_i_h: f64,
        /// Pitch loop: \[rad/rad\].
        k_theta: f64,
        /// Pitch loop: \[rad/(rad/s)\].
        k_q: f64,
        /// Pitch loop integral gain \[1/s\].
        #[serde(default)]
        k_i_theta: f64,
        /// H reference (deviation from the trim) \[m\].
        #[serde(default)]
        h_ref: Reference,
    },
    /// Roll-attitude hold: δa = −k_phi eφ − k_p e_p − k_i_phi ∫eφ.
    RollHold {
        /// \[rad/rad\].
        k_phi: f64,
        /// \[rad/(rad/s)\].
        k_p: f64,
        /// \[1/s\].
        #[serde(default)]
        k_i_phi: f64,
        /// φ reference \[rad\].
        #[serde(default)]
        phi_ref: Reference,
    },
    /// Heading hold around the roll loop: φ_ref = k_psi e_ψ.
    HeadingHold {
        /// \[rad/rad\].
        k_psi: f64,
        /// Roll loop \[rad/rad\].
        k_phi: f64,
        /// Roll loop \[rad/(rad/s)\].
        k_p: f64,
        /// ψ reference \[rad\].
        #[serde(default)]
        psi_ref: Reference,
    },
    /// Washed-out yaw damper: δr = k_r · s/(s + 1/washout_s) · r.
    YawDamper {
        /// \[rad/(rad/s)\].
        k_r: f64,
        /// Washout time constant \[s\] (none: a pure rate damper, no state).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        washout_s: Option<f64>,
    },
    /// Airspeed hold: δ(input) = k_v e_V + k_i_v ∫e_V on `pz_inhg` or `n_rpm`.
    AirspeedHold {
        /// \[unit/(m/s)\].
        k_v: f64,
        /// \[unit/(m/s s)\] (0: no integrator state).
        #[serde(default)]
        k_i_v: f64,
        /// `pz_inhg` (default) or `n_rpm`.
        #[serde(default = "default_throttle")]
        input: String,
        /// V reference \[m/s\].
        #[serde(default)]
        v_ref: Reference,
    },
}

fn default_throttle() -> String {
    "pz_inhg".into()
}

impl LoopSpec {
    /// The loop's kind as written (`pitch-hold`, `state-space`, …).
    pub fn kind(&self) -> &'static str {
        match self {
            LoopSpec::StateSpace { .. } => "state-space",
            LoopSpec::PitchHold { .. } => "pitch-hold",
            LoopSpec::AltitudeHold { .. } => "altitude-hold",
            LoopSpec::RollHold { .. } => "roll-hold",
            LoopSpec::HeadingHold { .. } => "heading-hold",
            LoopSpec::YawDamper { .. } => "yaw-damper",
            LoopSpec::AirspeedHold { .. } => "airspeed-hold",
        }
    }

    /// The loop's gains by key, for grid axes (`k_theta`, …; none for `state-space`).
    pub fn gain_mut(&mut self, key: &str) -> Option<&mut f64> {
        match self {
            LoopSpec::StateSpace { .. } => None,
            LoopSpec::PitchHold {
                k_theta,
                k_q,
                k_i_theta,
                ..
            } => match key {
                "k_theta" => Some(k_theta),
                "k_q" => Some(k_q),
                "k_i_theta" => Some(k_i_theta),
                _ => None,
            },
            LoopSpec::AltitudeHold {
                k_h,
                k_i_h,
                k_theta,
                k_q,
                k_i_theta,
                ..
            } => match key {
                "k_h" => Some(k_h),
                "k_i_h" => Some(k_i_h),
                "k_theta" => Some(k_theta),
                "k_q" => Some(k_q),
                "k_i_theta" => Some(k_i_theta),
                _ => None,
            },
            LoopSpec::RollHold {
                k_phi,
                k_p,
                k_i_phi,
                ..
            } => match key {
                "k_phi" => Some(k_phi),
                "k_p" => Some(k_p),
                "k_i_phi" => Some(k_i_phi),
                _ => None,
            },
            LoopSpec::HeadingHold {
                k_psi, k_phi, k_p, ..
            } => match key {
                "k_psi" => Some(k_psi),
                "k_phi" => Some(k_phi),
                "k_p" => Some(k_p),
                _ => None,
            },
            LoopSpec::YawDamper { k_r, .. } => (key == "k_r").then_some(k_r),
            LoopSpec::AirspeedHold { k_v, k_i_v, .. } => match key {
                "k_v" => Some(k_v),
                "k_i_v" => Some(k_i_v),
                _ => None,
            },
        }
    }
}

impl ControllerSpec {
    /// The loops' kinds joined by ` + ` (what refusals name).
    pub fn name(&self) -> String {
        if self.loops.is_empty() {
            return "(no loops)".into();
        }
        self.loops
            .iter()
            .map(LoopSpec::kind)
            .collect::<Vec<_>>()
            .join(" + ")
    }

    /// Every gain of every loop multiplied by `factor` (the general form's C and D
    /// rows too): the theory-only perturbation of the tests and the sweep's scale.
    pub fn scaled_gains(&self, factor: f64) -> ControllerSpec {
        let mut s = self.clone();
        for l in &mut s.loops {
            match l {
                LoopSpec::StateSpace { c, d, .. } => {
                    for row in c.iter_mut().chain(d.iter_mut()) {
                        for v in row {
                            *v *= factor;
                        }
                    }
                }
                _ => {
                    for key in GAIN_KEYS {
                        if let Some(g) = l.gain_mut(key) {
                            *g *= factor;
                        }
                    }
                }
            }
        }
        s
    }

    /// The references' event times (edges of blocks and ramps).
    pub fn events(&self) -> Vec<f64> {
        let mut ev = vec![];
        for l in &self.loops {
            let refs: Vec<&Reference> = match l {
                LoopSpec::StateSpace { reference, .. } => reference.iter().collect(),
                LoopSpec::PitchHold { theta_ref, .. } => vec![theta_ref],
                LoopSpec::AltitudeHold { h_ref, .. } => vec![h_ref],
                LoopSpec::RollHold { phi_ref, .. } => vec![phi_ref],
                LoopSpec::HeadingHold { psi_ref, .. } => vec![psi_ref],
                LoopSpec::YawDamper { .. } => vec![],
                LoopSpec::AirspeedHold { v_ref, .. } => vec![v_ref],
            };
            for r in refs {
                ev.extend(r.events());
            }
        }
        ev
    }

    /// Read a controller from TOML text: a `[controller]` table (as in a campaign).
    pub fn from_toml(text: &str) -> std::result::Result<Self, String> {
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct File {
            controller: ControllerSpec,
        }
        toml::from_str::<File>(text)
            .map(|f| f.controller)
            .map_err(|e| e.to_string().replace('\n', " "))
    }
}

/// Every gain key of the classic loops.
pub const GAIN_KEYS: [&str; 12] = [
    "k_theta",
    "k_q",
    "k_i_theta",
    "k_h",
    "k_i_h",
    "k_phi",
    "k_p",
    "k_i_phi",
    "k_psi",
    "k_r",
    "k_v",
    "k_i_v",
];
