//! CLI contract: JSON keys, exit codes, one-line errors.

use std::process::Command;

pub fn beaver(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_beaver-mc"))
        .args(args)
        .output()
        .expect("run beaver-mc");
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into(),
        String::from_utf8_lossy(&o.stderr).into(),
    )
}

#[test]
fn cli_trim_json_has_the_contract_keys() {
    let (code, out, _) = beaver(&["trim", "--speed", "45", "--altitude", "609.6", "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for k in [
        "x",
        "u",
        "alpha",
        "beta",
        "theta",
        "phi",
        "gamma",
        "de",
        "da",
        "dr",
        "df",
        "n",
        "pz",
        "residual",
        "iterations",
    ] {
        assert!(v.get(k).is_some(), "missing key {k}");
    }
    assert_eq!(v["x"].as_array().unwrap().len(), 12);
    assert_eq!(v["u"].as_array().unwrap().len(), 12);
    assert!((v["pz"].as_f64().unwrap() - 22.657375).abs() < 1e-5);
    assert!(v["residual"].as_f64().unwrap() <= 1e-10);
}

#[test]
fn cli_linearize_json_has_modes_and_matrices() {
    let (code, out, _) = beaver(&["linearize", "--altitude", "1828.8", "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["A"].as_array().unwrap().len(), 12);
    assert_eq!(v["B"].as_array().unwrap()[0].as_array().unwrap().len(), 12);
    let modes = v["modes"].as_array().unwrap();
    let names: Vec<&str> = modes.iter().map(|m| m["name"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        ["short_period", "phugoid", "dutch_roll", "roll", "spiral"]
    );
    let roll = &modes[3];
    assert!(roll["wn"].is_null() && roll["period"].is_null());
    assert!((roll["time_constant"].as_f64().unwrap() - 0.1948).abs() < 1e-4);
    let sp = &modes[0];
    assert!(sp["time_constant"].is_null());
    assert!((sp["eigenvalue"][0].as_f64().unwrap() + 2.1606).abs() < 1e-4);
}

#[test]
fn cli_bad_input_is_a_one_line_error_with_nonzero_status() {
    for args in [
        vec!["trim", "--speed", "-1"],
        vec!["trim", "--pz", "99"],
        vec!["trim", "--gamma", "0.3"],
        vec!["linearize", "--altitude", "nan"],
        vec!["trim", "--gamma", "0", "--pz", "20"],
    ] {
        let (code, out, err) = beaver(&args);
        assert_ne!(code, 0, "{args:?}");
        assert!(out.is_empty(), "{args:?} printed {out}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        // The first line is the whole error (clap may add a usage hint after it).
        let first = err.lines().next().unwrap_or_default();
        assert!(
            first.starts_with("error: ") && first.len() > 20,
            "{args:?}: {err}"
        );
    }
}
