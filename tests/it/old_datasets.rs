//! Old datasets stay readable (issue 29): `tests/data/datasets/release-0.1.0/` was
//! written by the build of 2026-12-16 (commit 36263b4), before the manifest recorded the
//! cells' run specs (`spec_resolved.cell_runs`); `release-0.1.0.analysis.json` is that
//! build's `analyze --json` of it. Today's library must verify it intact and analyse it
//! to the same JSON — every verdict, check, count and name exactly, every statistic and
//! theory value to rounding (`same`) — through the reader's path for manifests without
//! run specs.

use std::path::{Path, PathBuf};

fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/datasets")
}

#[test]
fn old_dataset_of_release_0_1_0_analyses_to_its_verdicts() {
    let dir = data().join("release-0.1.0");
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    // The path under test: a manifest of a build before the run specs were recorded.
    assert!(manifest["spec_resolved"].get("cell_runs").is_none());
    let v = beaver_mc::verify(&dir).unwrap();
    assert!(v.intact(), "{:?}", v.problems);
    assert_eq!((v.blocks_committed, v.blocks_total), (5, 5));
    let an = beaver_mc::analyze(&dir, &Default::default()).unwrap();
    let now = serde_json::to_value(&an).unwrap();
    let then: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(data().join("release-0.1.0.analysis.json")).unwrap(),
    )
    .unwrap();
    let judged = then["results"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| !r["verdict"].is_null())
        .count();
    assert!(judged >= 6, "{judged} judged results in the golden");
    assert_eq!(now["pass"], then["pass"]);
    let mut diffs = vec![];
    same(&now, &then, "", &mut diffs);
    assert!(
        diffs.is_empty(),
        "today's analysis of the 0.1.0 dataset differs from 0.1.0's own: {diffs:#?}"
    );
}

/// `a` and `b` are the same JSON: every key, string, flag and count equal, every other
/// number within 1e-12 relative. (Issue 30 item 13 computes the variance-ratio check on
/// normalised values, so that it is scale-free: its value, SE and limit move by a few
/// ulps, ≤ 4e-16 relative here; 1e-12 is the rounding bound of a re-ordered sum of the
/// ≤ 10⁴ terms of these statistics, n·ε ≈ 2e-12, not a tuned figure. A reader that mixes
/// up cells, runs or channels moves them by far more.)
fn same(a: &serde_json::Value, b: &serde_json::Value, at: &str, diffs: &mut Vec<String>) {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let keys: std::collections::BTreeSet<_> = x.keys().chain(y.keys()).collect();
            for k in keys {
                match (x.get(k), y.get(k)) {
                    (Some(u), Some(v)) => same(u, v, &format!("{at}.{k}"), diffs),
                    _ => diffs.push(format!("{at}.{k}: present on one side only")),
                }
            }
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            for (i, (u, v)) in x.iter().zip(y).enumerate() {
                same(u, v, &format!("{at}[{i}]"), diffs);
            }
        }
        (Value::Number(x), Value::Number(y)) if x.is_f64() || y.is_f64() => {
            let (u, v) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            if (u - v).abs() > 1e-12 * u.abs().max(v.abs()) {
                diffs.push(format!("{at}: {u} vs {v}"));
            }
        }
        _ if a == b => {}
        _ => diffs.push(format!("{at}: {a} vs {b}")),
    }
}

/// The campaign a new manifest records (cells and run specs as resolved) is the campaign
/// that wrote it, bit for bit, for every shipped campaign: what the reader takes instead
/// of expanding the spec again.
#[test]
fn manifest_campaign_equals_the_expanded_campaign() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("campaigns");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let c = beaver_mc::campaign::Campaign::load(&p).unwrap();
        let id = c.identity();
        let manifest = serde_json::json!({
            "spec_as_given": id.raw, "spec_file": id.file, "spec_sha256": id.sha256,
            "spec_resolved": id.resolved,
        });
        // Through JSON text, as the manifest is written and read.
        let text = serde_json::to_string_pretty(&manifest).unwrap();
        let back: serde_json::Value = serde_json::from_str(&text).unwrap();
        let r = beaver_mc::campaign::Campaign::from_manifest(&back, Path::new("manifest.json"))
            .unwrap();
        assert_eq!(r.cells.len(), c.cells.len());
        for (a, b) in r.cells.iter().zip(&c.cells) {
            // Bit for bit: the JSON of each (NaN as null) and the run specs' numbers.
            assert_eq!(
                serde_json::to_string(a).unwrap(),
                serde_json::to_string(b).unwrap()
            );
            assert_eq!(
                serde_json::to_string(&a.run).unwrap(),
                serde_json::to_string(&b.run).unwrap(),
                "{}: cell {}",
                p.display(),
                a.cell_index
            );
            assert_eq!(format!("{:?}", a.run), format!("{:?}", b.run));
        }
        assert_eq!(r.spec.campaign, c.spec.campaign);
        assert_eq!(r.sha256, c.sha256);
        n += 1;
    }
    assert!(n >= 13, "{n} campaigns");
    // A forged hash is refused, not analysed.
    let c = beaver_mc::campaign::Campaign::load(&dir.join("quick.toml")).unwrap();
    let id = c.identity();
    let forged = serde_json::json!({
        "spec_as_given": id.raw, "spec_file": id.file, "spec_sha256": "00",
        "spec_resolved": id.resolved,
    });
    assert!(beaver_mc::campaign::Campaign::from_manifest(&forged, Path::new("m")).is_err());
}
