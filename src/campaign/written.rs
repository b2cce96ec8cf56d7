//! What the dataset is told of a campaign: its identity and resolved form for the
//! manifest ([`CampaignIdentity`]), and for the block writer ([`BlockContext`]) the
//! channels and the `runs/` settings columns of every cell — declared here, in their
//! documented order (docs/dataset.md), so that the on-disk format needs no campaign type.

use super::expand::Cell;
use super::Campaign;
use crate::dataset::manifest::CampaignIdentity;
use crate::dataset::schema::{BlockContext, CellColumn, CellValues};
use crate::error::{Error, Result};
use std::path::Path;

impl Campaign {
    /// The manifest's view of this campaign: the spec as given and as resolved (the
    /// campaign section, the cells, each cell's run spec, the counts).
    pub fn identity(&self) -> CampaignIdentity {
        let runs: Vec<_> = self.cells.iter().map(|c| &c.run).collect();
        let resolved = serde_json::json!({
            "campaign": self.spec.campaign, "cells": self.cells, "cell_runs": runs,
            "n_cells": self.n_cells(), "replicates": self.spec.campaign.replicates,
            "n_runs": self.n_runs(), "block_size": self.block_size(), "n_blocks": self.n_blocks(),
            "channels": self.written_channels().to_vec(),
        });
        CampaignIdentity {
            name: self.spec.campaign.name.clone(),
            file: self.file.clone(),
            raw: self.raw.clone(),
            sha256: self.sha256.clone(),
            resolved,
            n_blocks: self.n_blocks(),
        }
    }

    /// Check that `out` is absent, empty or holds this very campaign (its manifest and
    /// every block marker carry this spec's hash), as [`super::execute`] does before it
    /// writes.
    pub fn check_out(&self, out: &Path) -> Result<()> {
        crate::dataset::manifest::check_out(&self.identity(), out)
    }

    /// The block writer's view of this campaign.
    pub fn block_context(&self) -> BlockContext {
        let cs = &self.spec.campaign;
        BlockContext {
            spec_sha256: self.sha256.clone(),
            seed: cs.seed,
            block_size: self.block_size(),
            n_runs: self.n_runs(),
            output_rate_hz: cs.output_rate,
            welch: self.welch_config(),
            psd_channels: cs.psd.channels.clone(),
            written_channels: self.written_channels(),
            timeseries_channels: self.timeseries_selection().map(|(_, ch)| ch),
            rotational: self.rotational(),
            controller: self.cells.iter().any(|c| c.run.controller.is_some()),
            cell_columns: cell_columns(&self.cells),
        }
    }
}

/// The settings columns of `runs/` for `cells` (null where a setting does not apply);
/// the columns of later issues' settings only in campaigns that use them, so other
/// campaigns' runs/ tables are as before.
pub fn cell_columns(cells: &[Cell]) -> Vec<CellColumn> {
    let mut out = vec![];
    let num = |name: &'static str, f: fn(&Cell) -> f64| CellColumn {
        name,
        values: CellValues::Numbers(cells.iter().map(f).collect()),
    };
    let name = |name: &'static str, f: &dyn Fn(&Cell) -> String| CellColumn {
        name,
        values: CellValues::Names(cells.iter().map(f).collect()),
    };
    out.push(num("speed_mps", |c| c.speed_mps));
    out.push(num("altitude_m", |c| c.altitude_m));
    out.push(num("flaps_rad", |c| c.flaps_rad));
    out.push(num("rpm", |c| c.rpm));
    out.push(num("gamma_rad", |c| c.gamma_rad));
    out.push(name("turbulence", &|c| c.turbulence.name().into()));
    out.push(num("sigma_u_mps", |c| c.sigma_u_mps));
    out.push(num("sigma_v_mps", |c| c.sigma_v_mps));
    out.push(num("sigma_w_mps", |c| c.sigma_w_mps));
    out.push(num("length_u_m", |c| c.length_u_m));
    out.push(num("length_v_m", |c| c.length_v_m));
    out.push(num("length_w_m", |c| c.length_w_m));
    out.push(name("length_convention", &|c| {
        c.length_convention.name().into()
    }));
    out.push(name("filter", &|c| c.filter.name().into()));
    out.push(name("noise", &|c| c.noise.name().into()));
    out.push(num("noise_dt_s", |c| c.noise_dt_s));
    out.push(name("start", &|c| c.start.name().into()));
    out.push(name("integrator", &|c| c.integrator.name().into()));
    out.push(num("rtol", |c| c.rtol));
    out.push(num("atol", |c| c.atol));
    out.push(num("min_step_s", |c| c.min_step_s));
    out.push(num("max_step_s", |c| c.max_step_s));
    out.push(num("step_s", |c| c.step_s));
    out.push(name("min_step_policy", &|c| {
        c.min_step_policy.name().into()
    }));
    // Issue 19's linear model, issue 20's spectrum and rotational gusts, fixed states.
    if cells.iter().any(|c| !c.model.is_nonlinear()) {
        out.push(name("model", &|c| c.model.name().into()));
    }
    if cells.iter().any(|c| !c.spectrum.is_dryden()) {
        out.push(name("spectrum", &|c| c.spectrum.name().into()));
    }
    if cells.iter().any(|c| c.rotational) {
        out.push(name("rotational", &|c| c.rotational.to_string()));
    }
    if cells.iter().any(|c| !c.fix_states.is_empty()) {
        out.push(name("fix_states", &|c| c.fix_states.to_string()));
    }
    // Issue 34's controller: the variant's swept gains ("off" in open-loop cells).
    if cells.iter().any(|c| c.controller.is_some()) {
        out.push(name("controller", &|c| {
            c.controller.clone().unwrap_or_else(|| "off".into())
        }));
    }
    out
}

impl Campaign {
    /// The campaign a dataset holds, from its manifest as written: the campaign section,
    /// the cells and their run specs as resolved at write time (`spec_resolved.campaign`,
    /// `.cells`, `.cell_runs`), so a dataset reads the same whatever a later build's
    /// expansion would make of its spec. The spec as given is kept and parsed as TOML, but
    /// not expanded again. A manifest written before the run specs were recorded (no
    /// `cell_runs`: datasets of builds before issue 29) has no other record of them, so
    /// its spec is expanded again, as those builds did.
    pub fn from_manifest(manifest: &serde_json::Value, path: &Path) -> Result<Campaign> {
        let bad = |what: &str| Error::Content {
            path: Some(path.display().to_string()),
            what: what.to_string(),
        };
        let raw = manifest["spec_as_given"]
            .as_str()
            .ok_or_else(|| bad("no spec_as_given"))?;
        let file = manifest["spec_file"].as_str().unwrap_or("spec");
        let resolved = &manifest["spec_resolved"];
        let Some(runs) = resolved.get("cell_runs") else {
            return Campaign::parse(raw, file);
        };
        let mut spec: super::spec::CampaignSpec =
            toml::from_str(raw).map_err(|e| Error::spec(file, None, e.to_string().trim_end()))?;
        spec.campaign = serde_json::from_value(resolved["campaign"].clone())
            .map_err(|e| bad(&format!("spec_resolved.campaign: {e}")))?;
        let mut cells: Vec<Cell> = serde_json::from_value(resolved["cells"].clone())
            .map_err(|e| bad(&format!("spec_resolved.cells: {e}")))?;
        let runs: Vec<crate::sim::RunSpec> = serde_json::from_value(runs.clone())
            .map_err(|e| bad(&format!("spec_resolved.cell_runs: {e}")))?;
        if runs.len() != cells.len() || cells.is_empty() {
            return Err(bad(&format!(
                "spec_resolved: {} cells but {} run specs",
                cells.len(),
                runs.len()
            )));
        }
        for (i, (cell, run)) in cells.iter_mut().zip(runs).enumerate() {
            if cell.cell_index != i as u64 {
                return Err(bad(&format!(
                    "spec_resolved.cells[{i}]: cell_index {}",
                    cell.cell_index
                )));
            }
            cell.run = run;
        }
        let c = Campaign::assemble(file, raw, spec, cells);
        if manifest["spec_sha256"].as_str() != Some(c.sha256.as_str()) {
            return Err(bad("spec_sha256 is not the hash of spec_as_given"));
        }
        Ok(c)
    }
}
