//! Trims of a campaign's cells, once per distinct operating point.

use super::Campaign;
use crate::trim::{trim, TrimPoint};
use std::collections::BTreeMap;

/// Trims, once per distinct operating point (a failed trim is kept as its error).
/// The cache key is the whole trim request and the model's β̇ mode (their `Debug` text,
/// which spells every f64 exactly), not only the fields campaigns vary today.
pub(crate) fn trims(c: &Campaign) -> Vec<crate::error::Result<TrimPoint>> {
    trims_counted(c).0
}

/// [`trims`] and how many were computed (the distinct operating points).
pub(super) fn trims_counted(c: &Campaign) -> (Vec<crate::error::Result<TrimPoint>>, usize) {
    let mut cache: BTreeMap<String, crate::error::Result<TrimPoint>> = BTreeMap::new();
    let trims = c
        .cells
        .iter()
        .map(|cell| {
            let t = &cell.run.trim;
            let key = format!("{t:?} {:?}", cell.run.betadot_mode);
            if let Some(ic) = &cell.run.initial {
                // A saved initial condition: no trim (docs/linear.md).
                let m = crate::model::Beaver {
                    betadot_mode: cell.run.betadot_mode,
                };
                return Ok(ic.start_point(&m, *t));
            }
            debug_assert_eq!(t.vertical, crate::trim::Vertical::Gamma(cell.gamma_rad));
            cache
                .entry(key)
                .or_insert_with(|| {
                    trim(
                        &crate::model::Beaver {
                            betadot_mode: cell.run.betadot_mode,
                        },
                        t,
                    )
                })
                .clone()
        })
        .collect();
    (trims, cache.len())
}

/// The trims of every cell, refusing the campaign when an operating point cannot be
/// trimmed (naming the first such cell): campaigns trim before any run, so no dataset
/// of `trim_failed` runs is written. Also returns how many trims were computed.
pub(crate) fn trims_checked(c: &Campaign) -> crate::error::Result<(Vec<TrimPoint>, usize)> {
    let (trims, n) = trims_counted(c);
    let mut out = Vec::with_capacity(trims.len());
    for (cell, t) in c.cells.iter().zip(trims) {
        match t {
            Ok(tp) => {
                if let Some(ctrl) = &cell.run.controller {
                    // The closed loop judged at the cell's trim before any run.
                    crate::sim::closed_loop_law(&cell.run, ctrl, &tp)
                        .map_err(|e| super::controller::at_cell(&c.file, cell.cell_index, e))?;
                }
                out.push(tp)
            }
            Err(why) => {
                return Err(crate::error::Error::CellTrim {
                    file: c.file.clone(),
                    cell: cell.cell_index,
                    speed_mps: cell.speed_mps,
                    altitude_m: cell.altitude_m,
                    flaps_rad: cell.flaps_rad,
                    rpm: cell.rpm,
                    gamma_rad: cell.gamma_rad,
                    source: Box::new(why),
                })
            }
        }
    }
    Ok((out, n))
}
