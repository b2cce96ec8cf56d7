//! A campaign's `[controller]` section: the controller of every cell, its classic
//! loops' gains given as a value or a list — each list a grid axis (`controller.loop[0].k_h
//! = [0.002, 0.004]`), the variants the cartesian product of the lists, in the order the
//! gains are written (the last varies fastest).

use super::spec::spec_err;
use crate::control::spec::GAIN_KEYS;
use crate::control::{ControllerSpec, Law};
use crate::error::{Error, Result};

/// One controller of the grid and its label (the swept gains, `k_h=0.004 k_theta=1.5`;
/// `on` when nothing is swept).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Variant {
    pub(super) spec: ControllerSpec,
    pub(super) label: String,
}

/// The variants of `table` (the `[controller]` section of `file`), each checked for its
/// names, sizes and settings (the stability is judged at the cells' trims).
pub(super) fn variants(file: &str, table: &toml::Table) -> Result<Vec<Variant>> {
    // The swept gains: (loop index, key, values).
    let mut axes: Vec<(usize, String, Vec<f64>)> = vec![];
    if let Some(toml::Value::Array(loops)) = table.get("loop") {
        for (i, l) in loops.iter().enumerate() {
            let Some(t) = l.as_table() else { continue };
            for (k, v) in t {
                if let (true, toml::Value::Array(vals)) = (GAIN_KEYS.contains(&k.as_str()), v) {
                    let at = format!("controller.loop[{i}].{k}");
                    let nums = vals
                        .iter()
                        .map(|x| {
                            x.as_float()
                                .or(x.as_integer().map(|n| n as f64))
                                .filter(|f| f.is_finite())
                                .ok_or_else(|| spec_err(file, &at, "gains must be finite numbers"))
                        })
                        .collect::<Result<Vec<f64>>>()?;
                    if nums.is_empty() {
                        return Err(spec_err(file, &at, "empty list (give at least one value)"));
                    }
                    axes.push((i, k.clone(), nums));
                }
            }
        }
    }
    let total: usize = axes.iter().map(|a| a.2.len()).product();
    if total > super::MAX_CELLS {
        return Err(spec_err(file, "controller", "too many gain combinations"));
    }
    let mut out = Vec::with_capacity(total);
    for flat in 0..total {
        let mut t = table.clone();
        let mut rem = flat;
        let mut idx = vec![0; axes.len()];
        for k in (0..axes.len()).rev() {
            idx[k] = rem % axes[k].2.len();
            rem /= axes[k].2.len();
        }
        let mut label = vec![];
        for ((i, key, vals), &j) in axes.iter().zip(&idx) {
            let v = vals[j];
            if let Some(toml::Value::Array(loops)) = t.get_mut("loop") {
                if let Some(toml::Value::Table(l)) = loops.get_mut(*i) {
                    l.insert(key.clone(), toml::Value::Float(v));
                }
            }
            label.push(format!("{key}={v}"));
        }
        let spec: ControllerSpec = toml::Value::Table(t)
            .try_into()
            .map_err(|e: toml::de::Error| spec_err(file, "controller", e.message()))?;
        Law::new(&spec, &[0.0; 12]).map_err(|e| spec_err(file, "controller", e))?;
        out.push(Variant {
            spec,
            label: if label.is_empty() {
                "on".into()
            } else {
                label.join(" ")
            },
        });
    }
    Ok(out)
}

/// A cell's controller refused at its trim (unstable there), naming the file and the
/// cell beside the loops.
pub(super) fn at_cell(file: &str, cell: u64, e: Error) -> Error {
    match e {
        Error::Controller { loop_name, fault } => Error::Controller {
            loop_name: format!("{loop_name}, {file} cell {cell}"),
            fault,
        },
        other => other,
    }
}
