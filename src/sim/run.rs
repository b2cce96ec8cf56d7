//! One run's entry: trim (or the saved start), then the plain nonlinear run or a
//! variant (fixed states, the linear model), over the states with or without the
//! rotational gusts.

use super::aircraft::Aircraft;
use super::channels::CHANNELS;
use super::driver::integrate;
use super::spec::{RunOutput, RunSpec, Status};
use super::{NZ, NZR};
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
            })
        }
        Err(e) => Err(e),
    }
}

/// Run from an already computed trim point (campaigns trim once per operating point).
pub fn simulate_from(spec: &RunSpec, trim_point: &TrimPoint) -> Result<RunOutput> {
    spec.validate()?;
    match (spec.is_variant(), spec.rotational()) {
        (true, false) => super::variant::simulate_variant::<NZ>(spec, trim_point),
        (true, true) => super::variant::simulate_variant::<NZR>(spec, trim_point),
        (false, false) => run_plain::<NZ>(spec, trim_point),
        (false, true) => run_plain::<NZR>(spec, trim_point),
    }
}

/// The plain nonlinear run over N states ([`NZ`], or [`NZR`] with rotational gusts).
fn run_plain<const N: usize>(spec: &RunSpec, trim_point: &TrimPoint) -> Result<RunOutput>
where
    nalgebra::Const<N>: nalgebra::DimMin<nalgebra::Const<N>, Output = nalgebra::Const<N>>,
{
    let (mut sys, mut z) = Aircraft::start::<N>(spec, trim_point);
    Ok(integrate(spec, &mut sys, &mut z)?.single_run(trim_point))
}
