//! Ownership of a dataset folder: the campaign claim (`_campaign.json`, created
//! exclusively before any block, so a folder holds one campaign) and the block claims
//! (`_claims/block-NNNNNN.json`, created exclusively by the process that runs the
//! block, so a block has one writer, across processes, shards and the nodes of a
//! shared file system).
//!
//! A claim names its holder — host, process id and the process's start time (so a
//! reused pid is not taken for the holder) — and is refreshed while the block runs
//! (its modification time, every [`HEARTBEAT`]). A claim is stale when its holder is
//! gone: on this host, no process with that pid and start time; on another host, no
//! refresh for [`STALE_AFTER`]. A stale claim is taken over by a process run with
//! `--resume` (docs/dataset.md "Claims").

use crate::error::{Error, HeldCampaign, Result};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

/// How often a live claim is refreshed.
pub const HEARTBEAT: Duration = Duration::from_secs(30);
/// A claim of another host not refreshed for this long is stale.
pub const STALE_AFTER: Duration = Duration::from_secs(600);

/// Who holds a claim.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Holder {
    /// Host name.
    pub host: String,
    /// Process id.
    pub pid: u32,
    /// The process's start time (clock ticks since boot, /proc/PID/stat field 22); 0
    /// where unknown.
    pub start_ticks: u64,
}

impl Holder {
    /// This process.
    pub fn me() -> Holder {
        let pid = std::process::id();
        Holder {
            host: host_name(),
            pid,
            start_ticks: start_ticks(pid).unwrap_or(0),
        }
    }

    /// Is the holder, on this host, still running?
    fn alive_here(&self) -> bool {
        match start_ticks(self.pid) {
            Some(t) => self.start_ticks == 0 || t == self.start_ticks,
            None => false,
        }
    }
}

/// This machine's host name ("" when unknown).
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .unwrap_or_default()
}

/// The start time of process `pid` (field 22 of /proc/PID/stat), if it exists and is
/// not dead: a zombie (state Z, killed but not yet reaped by its parent) or a dying
/// process (X) holds nothing.
fn start_ticks(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    start_ticks_of(&stat)
}

/// [`start_ticks`] of the text of a /proc/PID/stat.
fn start_ticks_of(stat: &str) -> Option<u64> {
    // The command name (field 2) is in parentheses and may hold spaces.
    let rest = stat.get(stat.rfind(')')? + 2..)?;
    let mut fields = rest.split(' ');
    if matches!(fields.next()?, "Z" | "X" | "x") {
        return None;
    }
    fields.nth(18)?.parse().ok()
}

/// Remove the temporary files of atomic writes (`.NAME.tmp-HOST-PID-N`, see
/// [`super::parquet::temp_path`]) that dead processes of this host left in the dataset
/// at `out` (killed between writing and renaming). Those of live processes, and of
/// other hosts, are left alone. Returns how many were removed.
pub fn remove_dead_temporaries(out: &Path) -> usize {
    let host: String = host_name()
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    let mut dirs = vec![
        out.to_path_buf(),
        out.join("_blocks"),
        out.join("_claims"),
        out.join("stats"),
    ];
    for t in super::staging::TABLES {
        dirs.push(out.join(t));
        dirs.push(out.join("_staging").join(t));
    }
    let mut removed = 0;
    for d in dirs {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            let Some((_, tail)) = name.split_once(".tmp-").filter(|_| name.starts_with('.')) else {
                continue;
            };
            let mut fields = tail.rsplitn(3, '-');
            let (Some(_seq), Some(pid), Some(h)) = (fields.next(), fields.next(), fields.next())
            else {
                continue;
            };
            let Ok(pid) = pid.parse::<u32>() else {
                continue;
            };
            if h == host
                && pid != std::process::id()
                && start_ticks(pid).is_none()
                && std::fs::remove_file(e.path()).is_ok()
            {
                removed += 1;
            }
        }
    }
    removed
}

fn io(path: &Path, e: std::io::Error) -> Error {
    Error::io(path, e)
}

/// Create `path` with `bytes` only if it does not exist: `Ok(true)` when this call
/// created it, `Ok(false)` when it existed already. The content is written to a
/// temporary sibling first and hard-linked into place (atomic and exclusive, also on
/// NFS), so a reader never sees the file half-written. With `durable` the content is
/// synced first (the campaign claim; a block claim lost in a crash only means that the
/// block is run again).
pub fn create_exclusive(path: &Path, bytes: &[u8], durable: bool) -> Result<bool> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    }
    let tmp = super::parquet::temp_path(path);
    let written = std::fs::File::create(&tmp).and_then(|mut f| {
        f.write_all(bytes)?;
        if durable {
            f.sync_all()?;
        }
        Ok(())
    });
    let linked = written.and_then(|()| std::fs::hard_link(&tmp, path));
    let _ = std::fs::remove_file(&tmp);
    match linked {
        Ok(()) => Ok(true),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => Ok(false),
        Err(e) => Err(io(path, e)),
    }
}

/// The campaign claim of a folder (`_campaign.json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CampaignClaim {
    /// Campaign name.
    pub name: String,
    /// SHA-256 of the spec as given.
    pub spec_sha256: String,
    /// Numerics version of the build that claimed the folder.
    pub numerics: u32,
}

/// Path of the campaign claim.
pub fn campaign_claim_path(out: &Path) -> PathBuf {
    out.join("_campaign.json")
}

/// Claim `out` for `claim`'s campaign, or check that it holds that very campaign:
/// exactly one of several processes starting different campaigns at once wins; the
/// others get an error naming the campaign the folder holds.
pub fn claim_campaign(out: &Path, claim: &CampaignClaim) -> Result<()> {
    let path = campaign_claim_path(out);
    let text = serde_json::to_string_pretty(claim).expect("serialisable");
    if create_exclusive(&path, text.as_bytes(), true)? {
        return Ok(());
    }
    let held = read_campaign_claim(out)?.expect("the claim exists");
    if held.spec_sha256 != claim.spec_sha256 {
        return Err(Error::OtherCampaign {
            dir: out.display().to_string(),
            held: Some(HeldCampaign {
                name: held.name,
                spec_sha256: held.spec_sha256,
            }),
            this_sha256: claim.spec_sha256.clone(),
        });
    }
    Ok(())
}

/// The folder's campaign claim, if it has one.
pub fn read_campaign_claim(out: &Path) -> Result<Option<CampaignClaim>> {
    let path = campaign_claim_path(out);
    match super::digest::read_dataset_text(&path) {
        Ok(t) => serde_json::from_str(&t)
            .map(Some)
            .map_err(|e| Error::format(Some(&path), e)),
        Err(e) if super::digest::is_not_found(&e) => Ok(None),
        Err(e) => Err(e),
    }
}

/// Path of block `b`'s claim.
pub fn block_claim_path(out: &Path, b: u64) -> PathBuf {
    out.join("_claims").join(format!("block-{b:06}.json"))
}

/// What became of an attempt to claim a block.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BlockClaim {
    /// This process holds the block now.
    Claimed,
    /// A live process holds it.
    HeldBy(Holder),
}

/// Claim block `b` for this process. A stale claim (its holder gone) is taken over
/// when `take_stale` (a `--resume`); a live one is left to its holder.
pub fn claim_block(out: &Path, b: u64, take_stale: bool) -> Result<BlockClaim> {
    let path = block_claim_path(out, b);
    let me = Holder::me();
    let text = serde_json::to_string(&me).expect("serialisable");
    for _ in 0..3 {
        if create_exclusive(&path, text.as_bytes(), false)? {
            return Ok(BlockClaim::Claimed);
        }
        let Some(holder) = read_holder(&path)? else {
            continue; // released meanwhile: try again
        };
        if !(take_stale && is_stale(&path, &holder)?) {
            return Ok(BlockClaim::HeldBy(holder));
        }
        // Stale: remove it and try to create ours (another process may win the race,
        // and then holds the block).
        match std::fs::remove_file(&path) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(io(&path, e)),
        }
    }
    Ok(BlockClaim::HeldBy(
        read_holder(&path)?.unwrap_or_else(Holder::me),
    ))
}

/// The holder written in a claim file (None when it vanished, or is half-written).
fn read_holder(path: &Path) -> Result<Option<Holder>> {
    match super::digest::read_dataset_text(path) {
        Ok(t) => Ok(serde_json::from_str(&t).ok().or(Some(Holder {
            host: String::new(),
            pid: 0,
            start_ticks: 0,
        }))),
        Err(e) if super::digest::is_not_found(&e) => Ok(None),
        Err(e) => Err(e),
    }
}

/// Is the claim at `path` of `holder` stale?
fn is_stale(path: &Path, holder: &Holder) -> Result<bool> {
    if holder.host == host_name() && holder.pid != 0 {
        return Ok(!holder.alive_here());
    }
    let modified = std::fs::metadata(path)
        .and_then(|m| m.modified())
        .map_err(|e| io(path, e))?;
    let age = SystemTime::now()
        .duration_since(modified)
        .unwrap_or(Duration::ZERO);
    Ok(age > STALE_AFTER)
}

/// Refresh this process's claim of block `b` (its modification time).
pub fn refresh_block_claim(out: &Path, b: u64) {
    let path = block_claim_path(out, b);
    if let Ok(f) = std::fs::OpenOptions::new().append(true).open(&path) {
        let _ = f.set_modified(SystemTime::now());
    }
}

/// Release this process's claim of block `b` (after its commit, or when abandoning it).
pub fn release_block(out: &Path, b: u64) -> Result<()> {
    let path = block_claim_path(out, b);
    match std::fs::remove_file(&path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(io(&path, e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("beaver-mc-claims-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    /// One claim per block: a second claim by a live holder is refused; a stale claim
    /// of a dead process on this host is taken over only with `take_stale`.
    #[test]
    fn block_claims_are_exclusive_and_stale_ones_recovered() {
        let d = dir("block");
        assert_eq!(claim_block(&d, 3, false).unwrap(), BlockClaim::Claimed);
        assert!(
            matches!(claim_block(&d, 3, true).unwrap(), BlockClaim::HeldBy(h) if h == Holder::me())
        );
        release_block(&d, 3).unwrap();
        assert_eq!(claim_block(&d, 3, false).unwrap(), BlockClaim::Claimed);
        // A dead holder on this host: pid 0 is never a user process; use an impossible
        // start time of this very pid instead (a reused pid).
        let dead = Holder {
            start_ticks: u64::MAX,
            ..Holder::me()
        };
        std::fs::write(
            block_claim_path(&d, 4),
            serde_json::to_string(&dead).unwrap(),
        )
        .unwrap();
        assert!(matches!(
            claim_block(&d, 4, false).unwrap(),
            BlockClaim::HeldBy(_)
        ));
        assert_eq!(claim_block(&d, 4, true).unwrap(), BlockClaim::Claimed);
        std::fs::remove_dir_all(d).unwrap();
    }

    /// A folder claimed by one campaign refuses another; the same campaign is let in.
    #[test]
    fn campaign_claim_admits_one_campaign() {
        let d = dir("campaign");
        let a = CampaignClaim {
            name: "a".into(),
            spec_sha256: "aa".into(),
            numerics: 4,
        };
        claim_campaign(&d, &a).unwrap();
        claim_campaign(&d, &a).unwrap();
        let b = CampaignClaim {
            name: "b".into(),
            spec_sha256: "bb".into(),
            ..a.clone()
        };
        let e = claim_campaign(&d, &b).unwrap_err().to_string();
        assert!(e.contains("holds campaign 'a'"), "{e}");
        std::fs::remove_dir_all(d).unwrap();
    }
}
