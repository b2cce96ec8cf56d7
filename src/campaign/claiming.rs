//! Which blocks this process runs: this shard's blocks without a marker, and — when
//! resuming — committed blocks found damaged, uncommitted again so that they are redone
//! (their damage reported). Interrupted commits are finished first. Claims of the
//! blocks themselves are taken as each block starts ([`crate::dataset::claims`]).

use super::{Campaign, Shard};
use crate::dataset::blocks::marker_files;
use crate::dataset::claims::{claim_block, release_block, BlockClaim};
use crate::dataset::integrity::{check_block, check_marker, Expected};
use crate::dataset::staging::{clean_block, roll_forward};
use crate::dataset::{blocks::marker_path, committed_blocks};
use crate::error::{Error, Result};
use std::path::Path;

/// The blocks of one execution.
#[derive(Debug, Default)]
pub(super) struct Plan {
    /// This shard's blocks.
    pub mine: Vec<u64>,
    /// The blocks to run, in order.
    pub todo: Vec<u64>,
    /// Committed blocks found damaged and uncommitted again: (block, what was wrong).
    pub redone: Vec<(u64, String)>,
}

/// The plan of shard `shard` of `c` in `out`; with `resume`, damaged committed blocks
/// are uncommitted (when this process can claim them) and redone.
pub(super) fn plan(c: &Campaign, out: &Path, shard: Shard, resume: bool) -> Result<Plan> {
    // A marker file that cannot be read, or whose name gives another block, is not
    // taken for any block: the dataset is refused.
    for f in marker_files(out) {
        let m = f.marker?;
        if f.named_block != Some(m.block) {
            return Err(Error::Damaged {
                dir: out.display().to_string(),
                problems: vec![crate::error::Damage::Forged {
                    marker: f.name.clone(),
                    why: format!("holds block {}, not the block its name gives", m.block),
                }],
                blocks: 1,
            });
        }
    }
    let committed = committed_blocks(out)?;
    let expected = Expected {
        spec_sha256: c.sha256.clone(),
        block_size: c.block_size(),
        n_runs: c.n_runs(),
        n_blocks: c.n_blocks(),
    };
    let mine: Vec<u64> = (0..c.n_blocks())
        .filter(|b| b % shard.count == shard.index)
        .collect();
    let mut plan = Plan {
        mine: mine.clone(),
        ..Plan::default()
    };
    for b in mine {
        let Some(m) = committed.get(&b) else {
            plan.todo.push(b);
            continue;
        };
        if !resume {
            continue;
        }
        roll_forward(out, m)?;
        let name = format!("block-{b:06}.json");
        let damage: Vec<String> = check_marker(m, &name, &expected)
            .into_iter()
            .chain(check_block(out, m))
            .filter(|d| d.is_fatal())
            .map(|d| d.to_string())
            .collect();
        if damage.is_empty() {
            continue;
        }
        if claim_block(out, b, true)? != BlockClaim::Claimed {
            continue; // a live process is at it
        }
        let marker = marker_path(out, b);
        std::fs::remove_file(&marker).map_err(|e| Error::io(&marker, e))?;
        clean_block(out, b)?;
        release_block(out, b)?;
        plan.redone.push((b, damage.join("; ")));
        plan.todo.push(b);
    }
    Ok(plan)
}
