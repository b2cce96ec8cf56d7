//! One run's entry: trim (or the saved start), then the plain nonlinear run or a
//! variant (fixed states, the linear model), over the states with or without the
//! rotational gusts.

use super::aircraft::Aircraft;
use super::channels::CHANNELS;
use super::driver::integrate;
use super::spec::{RunOutput, RunSpec, Status};
use super::{NZ, NZC, NZR};
use crate::control::{ClosedLoop, Law};
use crate::error::{Error, Result};
use crate::integrate::Stats;
use crate::model::Beaver;
use crate::trim::{trim, TrimPoint};

/// Trim at `spec.trim`, then run.
pub fn simulate(spec: &RunSpec) -> Result<RunOutput> {
    spec.validate()?;
    let model = Beaver {
        betadot_mode: spec.betadot_mode,
    };
    if let Some(ic) = &spec.initial {
        return simulate_from(spec, &ic.start_point(&model, spec.trim));
    }
    match trim(&model, &spec.trim) {
        Ok(t) => simulate_from(spec, &t),
        Err(e @ (Error::TrimImpossible { .. } | Error::TrimNoConvergence { .. })) => {
            Ok(RunOutput {
                status: Status::TrimFailed,
                message: e.to_string(),
                t_end_s: 0.0,
                stats: Stats::default(),
                trim: None,
                channels: vec![Vec::new(); CHANNELS.len()],
                predicted_ms: vec![],
                control: None,
            })
        }
        Err(e) => Err(e),
    }
}

/// Run from an already computed trim point (campaigns trim once per operating point).
pub fn simulate_from(spec: &RunSpec, trim_point: &TrimPoint) -> Result<RunOutput> {
    spec.validate()?;
    if let Some(c) = &spec.controller {
        // Closed loop (validate refuses it with rotational gusts): the law at this
        // trim, refused when its closed loop is unstable there.
        let law = closed_loop_law(spec, c, trim_point)?;
        return if spec.is_variant() {
            super::variant::simulate_variant::<NZC>(spec, trim_point, Some(law))
        } else {
            let (mut sys, mut z) = Aircraft::start::<NZC>(spec, trim_point);
            sys.ctrl = Some(Box::new(law));
            Ok(integrate(spec, &mut sys, &mut z)?.single_run(trim_point))
        };
    }
    match (spec.is_variant(), spec.rotational()) {
        (true, false) => super::variant::simulate_variant::<NZ>(spec, trim_point, None),
        (true, true) => super::variant::simulate_variant::<NZR>(spec, trim_point, None),
        (false, false) => run_plain::<NZ>(spec, trim_point),
        (false, true) => run_plain::<NZR>(spec, trim_point),
    }
}

/// The law of controller `c` at `trim_point`, its closed loop (the aircraft linearised
/// there, without the run's fixed states) checked for stability.
pub fn closed_loop_law(
    spec: &RunSpec,
    c: &crate::control::ControllerSpec,
    trim_point: &TrimPoint,
) -> Result<Law> {
    let model = Beaver {
        betadot_mode: spec.betadot_mode,
    };
    let (x0, u0) = (trim_point.x.to_vector(), trim_point.u.to_vector());
    let law = Law::new(c, &x0.into())?;
    // The trim must be an equilibrium of the closed loop: inside every position limit.
    for (&i, a) in law.inputs.iter().zip(&law.actuators) {
        if !(a.min..=a.max).contains(&u0[i]) {
            return Err(crate::error::Error::Controller {
                loop_name: law.name.clone(),
                fault: crate::error::ControllerFault::Setting {
                    key: format!("actuator.{}", crate::control::ACTUATED[i]),
                    why: format!(
                        "the trim value {:.6} lies outside [{}, {}]",
                        u0[i], a.min, a.max
                    ),
                },
            });
        }
    }
    let lin = crate::linearize::linearize(&model, &x0, &u0);
    ClosedLoop::new(&lin, &law).check_stable(&law)?;
    Ok(law)
}

/// The plain nonlinear run over N states ([`NZ`], or [`NZR`] with rotational gusts).
fn run_plain<const N: usize>(spec: &RunSpec, trim_point: &TrimPoint) -> Result<RunOutput>
where
    nalgebra::Const<N>: nalgebra::DimMin<nalgebra::Const<N>, Output = nalgebra::Const<N>>,
{
    let (mut sys, mut z) = Aircraft::start::<N>(spec, trim_point);
    Ok(integrate(spec, &mut sys, &mut z)?.single_run(trim_point))
}
