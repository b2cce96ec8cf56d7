//! `manifest.json` (the spec as given and resolved, provenance, progress) and the
//! check that a folder is empty or holds the very campaign about to run in it.

use super::blocks::{committed_blocks, NUMERICS_VERSION};
use super::claims::{claim_campaign, read_campaign_claim, CampaignClaim};
use crate::error::{Error, HeldCampaign, Result};
use std::collections::BTreeMap;
use std::path::Path;

/// UTC now as RFC 3339 (civil-from-days, H. Hinnant's algorithm).
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let (days, sod) = (secs.div_euclid(86400), secs.rem_euclid(86400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = if m <= 2 { y + 1 } else { y };
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        sod / 3600,
        sod % 3600 / 60,
        sod % 60
    )
}

/// What the manifest records of a campaign, and what a folder is checked against: plain
/// values (the campaign module makes them, `Campaign::identity`), so the on-disk format
/// needs no campaign type.
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignIdentity {
    /// Campaign name.
    pub name: String,
    /// Where the spec was read from.
    pub file: String,
    /// The spec as given.
    pub raw: String,
    /// SHA-256 of `raw`, hex.
    pub sha256: String,
    /// The spec as resolved (`spec_resolved`: the campaign section, the cells, their run
    /// specs, the counts).
    pub resolved: serde_json::Value,
    /// Number of blocks.
    pub n_blocks: u64,
}

/// Write `manifest.json` from the campaign's identity and the committed markers.
pub fn write_manifest(
    c: &CampaignIdentity,
    out: &Path,
    started_at: &str,
    finished_at: Option<&str>,
) -> Result<serde_json::Value> {
    let markers = committed_blocks(out)?;
    let mut by: BTreeMap<crate::sim::Status, u64> = BTreeMap::new();
    for m in markers.values() {
        for (k, v) in &m.runs_by_status {
            *by.entry(*k).or_insert(0) += v;
        }
    }
    let parts: Vec<&String> = markers.values().flat_map(|m| m.parts.iter()).collect();
    let manifest = serde_json::json!({
        "name": c.name,
        "spec_file": c.file,
        "spec_as_given": c.raw,
        "spec_sha256": c.sha256,
        "spec_resolved": c.resolved,
        "crate_version": env!("CARGO_PKG_VERSION"),
        "git_commit": env!("BEAVER_MC_GIT_COMMIT"),
        "schema_version": super::parquet::SCHEMA_VERSION,
        "numerics_version": NUMERICS_VERSION,
        "started_at": started_at,
        "finished_at": finished_at,
        "runs_by_status": by,
        "committed_blocks": markers.keys().collect::<Vec<_>>(),
        "n_blocks_committed": markers.len(),
        "complete": markers.len() as u64 == c.n_blocks,
        "parts": parts,
    });
    let text = serde_json::to_string_pretty(&manifest).expect("serialisable");
    super::parquet::write_atomic(&out.join("manifest.json"), text.as_bytes())?;
    Ok(manifest)
}

/// Check that `out` is absent, empty or holds this very campaign (its manifest and every
/// block marker carry this spec's hash), as the campaign's `execute` does before it writes.
pub fn check_out(c: &CampaignIdentity, out: &Path) -> Result<()> {
    held_campaign(c, out).map(|_| ())
}

/// Make `out` this campaign's: check that it is empty or holds this very campaign, then
/// claim it ([`super::claims::claim_campaign`]: of several processes starting different
/// campaigns at once exactly one wins). Returns the start time to keep.
pub(crate) fn prepare(c: &CampaignIdentity, out: &Path) -> Result<String> {
    let started = held_campaign(c, out)?;
    let claim = CampaignClaim {
        name: c.name.clone(),
        spec_sha256: c.sha256.clone(),
        numerics: NUMERICS_VERSION,
    };
    claim_campaign(out, &claim)?;
    if let Some(held) = read_campaign_claim(out)? {
        if held.numerics != NUMERICS_VERSION {
            return Err(Error::NumericsMismatch {
                dir: out.display().to_string(),
                block: None,
                found: held.numerics,
                this: NUMERICS_VERSION,
            });
        }
    }
    Ok(started)
}

/// Check that `out` is empty or holds this very campaign (by its manifest and markers);
/// returns the start time to keep.
fn held_campaign(c: &CampaignIdentity, out: &Path) -> Result<String> {
    let mpath = out.join("manifest.json");
    let markers = committed_blocks(out)?;
    for m in markers.values() {
        if m.spec_sha256 == c.sha256 && m.numerics != NUMERICS_VERSION {
            return Err(Error::NumericsMismatch {
                dir: out.display().to_string(),
                block: Some(m.block),
                found: m.numerics,
                this: NUMERICS_VERSION,
            });
        }
    }
    let text = match super::digest::read_dataset_text(&mpath) {
        Ok(t) => Some(t),
        Err(e) if super::digest::is_not_found(&e) => None,
        Err(e) => return Err(e),
    };
    if let Some(text) = text {
        let m: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| Error::format(Some(&mpath), e))?;
        let hash = m["spec_sha256"].as_str().unwrap_or_default();
        if hash != c.sha256 {
            return Err(Error::OtherCampaign {
                dir: out.display().to_string(),
                held: Some(HeldCampaign {
                    name: m["name"].as_str().unwrap_or("?").to_string(),
                    spec_sha256: hash.to_string(),
                }),
                this_sha256: c.sha256.clone(),
            });
        }
        return Ok(m["started_at"]
            .as_str()
            .map(str::to_string)
            .unwrap_or_else(utc_now));
    }
    for m in markers.values() {
        if m.spec_sha256 != c.sha256 {
            return Err(Error::OtherCampaign {
                dir: out.display().to_string(),
                held: None,
                this_sha256: c.sha256.clone(),
            });
        }
    }
    Ok(utc_now())
}
