//! What a block keeps of a finished run ([`RunRecord`]): per-channel statistics and
//! PSDs after the warm-up, the gusts' start-up mean squares, the decimated time series.

use super::Campaign;
use crate::dataset::schema::{ChannelCrossings, RunRecord};
use crate::sim::{RunOutput, Status, STARTUP_CHANNELS};
use crate::welch::Welch;

/// Statistics of a recorded channel after the warm-up: mean, variance (about the
/// mean, 1/n), min, max. NaN when nothing was recorded.
fn channel_stats(x: &[f64]) -> [f64; 4] {
    if x.is_empty() {
        return [f64::NAN; 4];
    }
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &v in x {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    [mean, var, lo, hi]
}

/// Samples of the start-up window T/N_eff = 2∫ρ² of each [`STARTUP_CHANNELS`] entry for
/// `cell` (none without turbulence; 0 for the rotational gusts of a cell without them):
/// the filters' own, as simulated (Dryden, the von Kármán modal filters, the augmented
/// rotational filters).
pub fn startup_samples(c: &Campaign, cell: u64) -> Option<[usize; 6]> {
    use crate::turbulence::rotational::{self, RotAxis};
    let cl = &c.cells[cell as usize];
    let t = cl.run.turbulence.as_ref()?;
    let fs = c.spec.campaign.output_rate;
    let samples = |w: f64| ((w * fs).round() as usize).max(1);
    let gust = crate::turbulence::Axis::ALL.map(|a| {
        samples(match t.spectrum {
            crate::sim::Spectrum::Dryden => {
                crate::turbulence::spectra::startup_window_s(&t.params, a, cl.speed_mps)
            }
            crate::sim::Spectrum::VonKarman => {
                crate::turbulence::von_karman::ModalFilter::new(&t.params, a, cl.speed_mps)
                    .startup_window_s()
            }
        })
    });
    let rot = RotAxis::ALL.map(|r| {
        if !t.rotational {
            return 0;
        }
        let b = crate::model::params::B_M;
        let ss = rotational::state_space(&t.params, t.spectrum, r, cl.speed_mps, b);
        samples(rotational::startup_window_s(&ss))
    });
    Some([gust[0], gust[1], gust[2], rot[0], rot[1], rot[2]])
}

fn startup_mean_squares(c: &Campaign, cell: u64, out: &RunOutput, skip: usize) -> [f64; 6] {
    let Some(n) = startup_samples(c, cell) else {
        return [f64::NAN; 6];
    };
    let mut ms = [f64::NAN; 6];
    for (a, ch) in STARTUP_CHANNELS.iter().enumerate() {
        let x = out.channel(ch).unwrap_or(&[]);
        if let Some(w) = x.get(skip..skip + n[a]).filter(|w| !w.is_empty()) {
            ms[a] = w.iter().map(|v| v * v).sum::<f64>() / n[a] as f64;
        }
    }
    ms
}

/// The mean over the output times after the warm-up of a run's predicted gust mean
/// squares (NaN when nothing was predicted or recorded).
fn predicted_mean_squares(pred: &[[f64; 3]], skip: usize) -> [f64; 3] {
    match pred.get(skip..) {
        Some(p) if !p.is_empty() => {
            std::array::from_fn(|a| p.iter().map(|m| m[a]).sum::<f64>() / p.len() as f64)
        }
        _ => [f64::NAN; 3],
    }
}

/// The crossing statistics of a completed turbulent run's `campaign.crossings`
/// channels after the warm-up: levels at level_sigma × the cell's σ of the gust, moments
/// about the gust's theoretical mean 0 (none for a channel of σ = 0).
fn crossings(c: &Campaign, cell: u64, out: &RunOutput, skip: usize) -> Vec<ChannelCrossings> {
    let cx = &c.spec.campaign.crossings;
    let Some(t) = c.cells[cell as usize].run.turbulence.as_ref() else {
        return vec![];
    };
    if out.status != Status::Completed {
        return vec![];
    }
    let mut v = vec![];
    for ch in &cx.channels {
        let Some(a) = crate::sim::GUST_CHANNELS.iter().position(|g| g == ch) else {
            continue;
        };
        let sigma = t.params.sigma()[a];
        if sigma <= 0.0 {
            continue;
        }
        let levels: Vec<f64> = cx.levels_sigma.iter().map(|l| l * sigma).collect();
        let x = out.channel(ch).expect("validated channel");
        let r = crate::stats::crossings::count::count(
            x.get(skip..).unwrap_or(&[]),
            &levels,
            0.0,
            sigma,
        );
        v.push(ChannelCrossings {
            channel: ch.clone(),
            levels_sigma: cx.levels_sigma.clone(),
            levels,
            level_unit: sigma,
            mean: 0.0,
            samples: r.samples,
            up_crossings: r.up_crossings,
            below: r.below,
            maxima: r.maxima,
            largest: r.largest,
            central_m3: r.central_m3,
            central_m4: r.central_m4,
        });
    }
    v
}

/// A finished run's record: statistics and PSDs after the warm-up, start-up mean
/// squares, the decimated time series when asked.
pub(super) fn summarise(
    c: &Campaign,
    welch: &mut Welch,
    run_index: u64,
    cell: u64,
    replicate: u64,
    out: RunOutput,
    wall_s: f64,
) -> RunRecord {
    let cs = &c.spec.campaign;
    let skip = c.warmup_samples();
    let ch_stats = out
        .channels
        .iter()
        .skip(1)
        .map(|ch| channel_stats(ch.get(skip..).unwrap_or(&[])))
        .collect();
    let startup_ms = startup_mean_squares(c, cell, &out, skip);
    let crossings = crossings(c, cell, &out, skip);
    let predicted_ms = predicted_mean_squares(&out.predicted_ms, skip);
    let psd = if out.status == Status::Completed {
        cs.psd
            .channels
            .iter()
            .map(|ch| {
                welch.psd(
                    &out.channel(ch).expect("validated channel")[skip..],
                    cs.output_rate,
                )
            })
            .collect()
    } else {
        vec![]
    };
    let ts = c.timeseries_selection().map(|(dec, chans)| {
        let pick = |x: &[f64]| {
            x.iter()
                .step_by(dec as usize)
                .copied()
                .collect::<Vec<f64>>()
        };
        let mut v = vec![pick(&out.channels[0])];
        v.extend(
            chans
                .iter()
                .map(|ch| pick(out.channel(ch).expect("validated channel"))),
        );
        v
    });
    RunRecord {
        run_index,
        cell,
        replicate,
        status: out.status,
        trim_residual: out.trim.as_ref().map_or(f64::NAN, |t| t.residual),
        message: out.message,
        t_end_s: out.t_end_s,
        stats: out.stats,
        ch_stats,
        startup_ms,
        predicted_ms,
        saturated_fraction: out
            .control
            .as_ref()
            .map_or(f64::NAN, |r| r.saturated_fraction),
        psd,
        ts,
        crossings,
        wall_s,
    }
}
