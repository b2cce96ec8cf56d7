//! The front door (issue 29): the top-level functions are the library's own calls, and
//! `execute` itself refuses a folder that holds a dataset unless it resumes.

use beaver_mc::campaign::{Campaign, ExecOptions};
use beaver_mc::integrate::{Method, Settings};
use beaver_mc::sim::{RunBuilder, RunSpec, TurbulenceRequest};

const SPEC: &str = r#"
[campaign]
name = "facade"
replicates = 2
duration = 4.0
block_size = 1
[campaign.psd]
nperseg = 64
channels = ["ug_mps", "vg_mps", "wg_mps"]
[integrator]
method = "rk4"
step = 0.01
"#;

/// The facade's trim is the FDC Beaver's trim, bit for bit; its linearisation's modes
/// are those of the model at that trim.
#[test]
fn facade_trim_and_linearize_are_the_library_calls() {
    let spec = beaver_mc::trim::TrimSpec::default();
    let a = beaver_mc::trim(&spec).unwrap();
    let b = beaver_mc::trim::trim(&beaver_mc::model::Beaver::fdc(), &spec).unwrap();
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
    let lin = beaver_mc::linearize(&spec, beaver_mc::fixed::FixedStates::NONE).unwrap();
    assert_eq!(
        format!("{:?}", lin.modes),
        format!("{:?}", lin.model.modes())
    );
    assert_eq!(lin.modes.len(), 5, "{:?}", lin.modes);
}

/// The builder makes the run spec the defaults and a literal make (what the CLI and a
/// campaign cell of OLOOP2 with rk4 make).
#[test]
fn run_builder_equals_the_literal_spec() {
    let built = RunBuilder::new()
        .integrator(Settings::fixed(Method::Rk4, 0.01))
        .turbulence_request(&TurbulenceRequest::default(), 609.6)
        .unwrap()
        .build()
        .unwrap();
    let literal = RunSpec {
        integrator: Settings::fixed(Method::Rk4, 0.01),
        ..RunSpec::default()
    };
    assert_eq!(format!("{built:?}"), format!("{literal:?}"));
    // Bad settings are refused by `build`.
    assert!(RunBuilder::new().output_rate_hz(f64::NAN).build().is_err());
}

/// `execute` into a folder holding a dataset: refused without `resume`, continued with
/// it (nothing re-run); `verify` and `open` see the committed blocks.
#[test]
fn facade_execute_refuses_a_dataset_unless_resuming() {
    let c = Campaign::parse(SPEC, "facade.toml").unwrap();
    let dir = std::env::temp_dir().join(format!("beaver-mc-facade-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let s = beaver_mc::execute(&c, &ExecOptions::new(&dir).threads(Some(1))).unwrap();
    assert_eq!(s.blocks_run, 2);
    let e = beaver_mc::execute(&c, &ExecOptions::new(&dir)).unwrap_err();
    assert!(e.to_string().contains("already holds a dataset"), "{e}");
    let again = beaver_mc::execute(&c, &ExecOptions::new(&dir).resume(true)).unwrap();
    assert_eq!((again.blocks_run, again.blocks_skipped), (0, 2));
    let v = beaver_mc::verify(&dir).unwrap();
    assert!(v.intact());
    assert_eq!((v.blocks_committed, v.blocks_total), (2, 2));
    let ds = beaver_mc::open(&dir).unwrap();
    assert!(ds.is_complete());
    let an = beaver_mc::analyze(&dir, &Default::default()).unwrap();
    assert_eq!(
        an.runs_by_status.get(&beaver_mc::sim::Status::Completed),
        Some(&2)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
