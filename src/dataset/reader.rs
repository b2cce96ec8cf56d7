//! The typed reader of a campaign dataset: the manifest as written, the committed blocks, and their `runs/`, `psd/` and `crossings/` rows decoded by the column names of
//! [`super::schema`] (null read as NaN). `analyze`, `report` and the tests read
//! through it.

use super::blocks::{committed_blocks, BlockMarker};
use super::parquet::read_parquet;
use super::schema::{predicted_column, startup_column, stat_column, ChannelCrossings, Stat};
use crate::error::{Error, Result};
use crate::names::Named;
use crate::sim::{Status, GUST_CHANNELS};
use arrow_array::{Array, Float64Array, RecordBatch, StringArray, UInt64Array};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A dataset opened for reading.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// Its folder.
    pub dir: PathBuf,
    /// `manifest.json` as written.
    pub manifest: serde_json::Value,
    /// Blocks of the campaign (`spec_resolved.n_blocks`).
    pub n_blocks: u64,
    /// Committed blocks by number.
    pub markers: BTreeMap<u64, BlockMarker>,
}

/// What the analysis reads of one run's row of `runs/`.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    /// Cell index.
    pub cell: u64,
    /// How the run ended.
    pub status: Status,
    /// (mean, variance) after the warm-up of each channel asked for.
    pub stats: BTreeMap<String, (f64, f64)>,
    /// Mean square of ug, vg, wg over the start-up window.
    pub startup: [f64; 6],
    /// The run's own predicted mean square of ug, vg, wg after the warm-up (per-step
    /// noise; NaN otherwise, and in datasets of builds before the column existed).
    pub predicted: [f64; 3],
}

impl RunSummary {
    /// Did the run complete?
    pub fn completed(&self) -> bool {
        self.status == Status::Completed
    }
}

fn col<'a, T: 'static>(b: &'a RecordBatch, name: &str) -> Result<&'a T> {
    b.column_by_name(name)
        .and_then(|c| c.as_any().downcast_ref::<T>())
        .ok_or_else(|| Error::Content {
            path: None,
            what: format!("column {name} missing or of the wrong type"),
        })
}

/// Value `i` of a float column, null read as NaN.
fn f64_at(a: &Float64Array, i: usize) -> f64 {
    if a.is_null(i) {
        f64::NAN
    } else {
        a.value(i)
    }
}

/// The bytes of the part at `path`, read to one byte past `recorded` at most (a grown
/// file is then seen by its size without reading it all).
fn read_part_bytes(path: &Path, recorded: Option<u64>) -> Result<Vec<u8>> {
    use std::io::Read;
    let file = crate::sim::limits::open_regular(path).map_err(|r| match r {
        crate::sim::limits::ReadRefusal::Io(e) => Error::io(path, e),
        crate::sim::limits::ReadRefusal::Refused(why) => Error::unreadable(path, why),
    })?;
    let mut out = vec![];
    let limit = recorded.map_or(u64::MAX, |b| b.saturating_add(1));
    file.take(limit)
        .read_to_end(&mut out)
        .map_err(|e| Error::io(path, e))?;
    Ok(out)
}

/// A part holding run `r`, which its block does not have, or twice.
fn run_index_damage(path: &Path, m: &BlockMarker, r: u64) -> Error {
    Error::unreadable(path, format!(
        "run_index {r} outside its block {} (runs {}..{}) or repeated: a part of another block or dataset",
        m.block,
        m.first_run,
        m.end_run
    ))
}

impl Dataset {
    /// Open the dataset at `dir`: its manifest, campaign and committed markers.
    pub fn open(dir: &Path) -> Result<Self> {
        let mpath = dir.join("manifest.json");
        let text = super::digest::read_dataset_text(&mpath)?;
        let manifest: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| Error::format(Some(&mpath), e))?;
        let n_blocks = manifest["spec_resolved"]["n_blocks"]
            .as_u64()
            .ok_or_else(|| Error::Content {
                path: Some(mpath.display().to_string()),
                what: "no spec_resolved.n_blocks".into(),
            })?;
        let markers = committed_blocks(dir)?;
        Ok(Dataset {
            dir: dir.to_path_buf(),
            manifest,
            n_blocks,
            markers,
        })
    }

    /// Are all the campaign's blocks committed?
    pub fn is_complete(&self) -> bool {
        self.markers.len() as u64 == self.n_blocks
    }

    /// The committed parts of table `table` (`runs`, `psd`, `timeseries`), in block order,
    /// each with its marker.
    fn parts(&self, table: &str) -> impl Iterator<Item = (&BlockMarker, PathBuf)> + '_ {
        let prefix = format!("{table}/");
        self.markers.values().flat_map(move |m| {
            m.parts
                .iter()
                .filter(|p| p.starts_with(&prefix))
                .map(move |p| (m, self.dir.join(p)))
                .collect::<Vec<_>>()
        })
    }

    /// The committed parts of `table` with their block numbers, in block order.
    pub fn part_list(&self, table: &str) -> Vec<(u64, PathBuf)> {
        self.parts(table).map(|(m, p)| (m.block, p)).collect()
    }

    /// The record batches of the committed part at `path` of block `block`. The part is
    /// read once, checked against its marker's record (size and SHA-256) and only then
    /// decoded: a part that differs is refused ([`Error::Damaged`]), never handed over.
    /// Parts of markers without checksums (builds before them) are decoded as they are.
    pub fn read_part(&self, block: u64, path: &Path) -> Result<Vec<RecordBatch>> {
        let m = self.markers.get(&block).ok_or_else(|| Error::Damaged {
            dir: self.dir.display().to_string(),
            problems: vec![crate::error::Damage::Inconsistent(format!(
                "block {block} is not committed"
            ))],
            blocks: 1,
        })?;
        self.read_checked(m, path)
    }

    fn read_checked(&self, m: &BlockMarker, path: &Path) -> Result<Vec<RecordBatch>> {
        let rel = path
            .strip_prefix(&self.dir)
            .unwrap_or(path)
            .to_string_lossy()
            .into_owned();
        let record = m.files.iter().find(|f| f.path == rel);
        let bytes = read_part_bytes(path, record.map(|r| r.bytes))?;
        if let Some(r) = record {
            let damage = if bytes.len() as u64 != r.bytes {
                Some(crate::error::Damage::Size {
                    part: rel.clone(),
                    recorded: r.bytes,
                    found: bytes.len() as u64,
                })
            } else if super::digest::sha256_hex(&bytes) != r.sha256 {
                Some(crate::error::Damage::Checksum(rel.clone()))
            } else {
                None
            };
            if let Some(d) = damage {
                return Err(Error::Damaged {
                    dir: self.dir.display().to_string(),
                    problems: vec![d],
                    blocks: 1,
                });
            }
        } else if !m.files.is_empty() {
            return Err(Error::Damaged {
                dir: self.dir.display().to_string(),
                problems: vec![crate::error::Damage::Inconsistent(format!(
                    "block {}: part {rel} has no record in its marker",
                    m.block
                ))],
                blocks: 1,
            });
        }
        super::parquet::decode_parquet(path, bytes::Bytes::from(bytes))
    }

    /// Every committed run's summary by run index, with (mean, variance) of `channels`.
    pub fn runs(&self, channels: &[&str]) -> Result<BTreeMap<u64, RunSummary>> {
        let mut runs = BTreeMap::new();
        for (m, path) in self.parts("runs") {
            let (batches, _) = read_parquet(&path)?;
            // Every run of the block exactly once, and nothing else (a part swapped for
            // another block's, or duplicated, is refused whatever its marker says).
            let mut seen = 0u64;
            for b in &batches {
                let ri = col::<UInt64Array>(b, "run_index")?;
                let ci = col::<UInt64Array>(b, "cell_index")?;
                let st = col::<StringArray>(b, "status")?;
                let mut stat_cols = Vec::with_capacity(channels.len());
                for ch in channels {
                    stat_cols.push((
                        *ch,
                        col::<Float64Array>(b, &stat_column(ch, Stat::Mean))?,
                        col::<Float64Array>(b, &stat_column(ch, Stat::Var))?,
                    ));
                }
                // u, v, w always; p, q, r where the campaign has rotational gusts.
                let mut startup_cols = Vec::with_capacity(6);
                // A column present but unreadable is a damaged dataset, not an absent one.
                for (k, g) in crate::sim::STARTUP_CHANNELS.iter().enumerate() {
                    let name = startup_column(g);
                    let present = k < 3 || b.column_by_name(&name).is_some();
                    startup_cols.push(if present {
                        Some(col::<Float64Array>(b, &name)?)
                    } else {
                        None
                    });
                }
                let optional = |name: fn(&str) -> String| -> Vec<Option<&Float64Array>> {
                    GUST_CHANNELS
                        .iter()
                        .map(|g| col::<Float64Array>(b, &name(g)).ok())
                        .collect()
                };
                let predicted_cols = optional(predicted_column);
                for i in 0..b.num_rows() {
                    let stats = stat_cols
                        .iter()
                        .map(|(ch, m, v)| (ch.to_string(), (f64_at(m, i), f64_at(v, i))))
                        .collect();
                    let at = |cols: &[Option<&Float64Array>], a: usize| {
                        cols[a].map_or(f64::NAN, |c| f64_at(c, i))
                    };
                    let predicted = std::array::from_fn(|a| at(&predicted_cols, a));
                    let startup = std::array::from_fn(|a| at(&startup_cols, a));
                    let status =
                        Status::from_name("status", st.value(i)).map_err(|e| Error::Content {
                            path: Some(path.display().to_string()),
                            what: format!("run {}: {e}", ri.value(i)),
                        })?;
                    let summary = RunSummary {
                        cell: ci.value(i),
                        status,
                        stats,
                        startup,
                        predicted,
                    };
                    let r = ri.value(i);
                    if !(m.first_run..m.end_run).contains(&r) || runs.insert(r, summary).is_some() {
                        return Err(run_index_damage(&path, m, r));
                    }
                    seen += 1;
                }
            }
            if seen != m.end_run.saturating_sub(m.first_run) {
                return Err(Error::unreadable(
                    &path,
                    format!(
                        "{seen} runs, its block {} has runs {}..{}",
                        m.block, m.first_run, m.end_run
                    ),
                ));
            }
        }
        Ok(runs)
    }

    /// Every committed PSD of `channels` by (run index, channel), bins in frequency order.
    pub fn psds(&self, channels: &[&str]) -> Result<BTreeMap<(u64, String), Vec<f64>>> {
        let mut psd: BTreeMap<(u64, String), Vec<f64>> = BTreeMap::new();
        for (m, path) in self.parts("psd") {
            let (batches, _) = read_parquet(&path)?;
            for b in &batches {
                let ri = col::<UInt64Array>(b, "run_index")?;
                let ch = col::<StringArray>(b, "channel")?;
                let p = col::<Float64Array>(b, "psd")?;
                for i in 0..b.num_rows() {
                    if !(m.first_run..m.end_run).contains(&ri.value(i)) {
                        return Err(run_index_damage(&path, m, ri.value(i)));
                    }
                    if !channels.contains(&ch.value(i)) {
                        continue;
                    }
                    // Bins are written in frequency order.
                    psd.entry((ri.value(i), ch.value(i).to_string()))
                        .or_default()
                        .push(p.value(i));
                }
            }
        }
        Ok(psd)
    }

    /// Every committed run's crossing statistics of `channels` by (run index, channel),
    /// levels in the order written; None when no committed block has a `crossings/`
    /// part (datasets of builds before issue 33, format version 1).
    pub fn crossings(
        &self,
        channels: &[&str],
    ) -> Result<Option<BTreeMap<(u64, String), ChannelCrossings>>> {
        let mut out: BTreeMap<(u64, String), ChannelCrossings> = BTreeMap::new();
        let mut any = false;
        for (m, path) in self.parts("crossings") {
            any = true;
            let (batches, _) = read_parquet(&path)?;
            for b in &batches {
                let u = |n: &str| col::<UInt64Array>(b, n);
                let f = |n: &str| col::<Float64Array>(b, n);
                let (ri, ch) = (u("run_index")?, col::<StringArray>(b, "channel")?);
                let (a, lv, up, below) = (
                    f("level_sigma")?,
                    f("level")?,
                    u("up_crossings")?,
                    u("samples_below")?,
                );
                let (unit, mean) = (f("level_unit")?, f("theory_mean")?);
                let (n, maxima) = (u("samples")?, u("maxima")?);
                let (largest, m3, m4) = (f("largest")?, f("moment3_sigma")?, f("moment4_sigma")?);
                for i in 0..b.num_rows() {
                    let r = ri.value(i);
                    if !(m.first_run..m.end_run).contains(&r) {
                        return Err(run_index_damage(&path, m, r));
                    }
                    if !channels.contains(&ch.value(i)) {
                        continue;
                    }
                    let e = out.entry((r, ch.value(i).to_string())).or_insert_with(|| {
                        ChannelCrossings {
                            channel: ch.value(i).to_string(),
                            levels_sigma: vec![],
                            levels: vec![],
                            level_unit: f64_at(unit, i),
                            mean: f64_at(mean, i),
                            samples: n.value(i),
                            up_crossings: vec![],
                            below: vec![],
                            maxima: maxima.value(i),
                            largest: f64_at(largest, i),
                            central_m3: f64_at(m3, i),
                            central_m4: f64_at(m4, i),
                        }
                    });
                    e.levels_sigma.push(f64_at(a, i));
                    e.levels.push(f64_at(lv, i));
                    e.up_crossings.push(up.value(i));
                    e.below.push(below.value(i));
                }
            }
        }
        Ok(any.then_some(out))
    }
}
