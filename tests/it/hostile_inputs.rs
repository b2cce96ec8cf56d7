//! check-series inputs of other tools (issue 30, item 18 and the cosmetic ones): Parquet
//! compressed with the codecs polars and pyarrow write, Float16 and dictionary-encoded
//! columns, a Parquet file named `.csv`, duplicate CSV column names.

use super::hostile_io::{ar1_csv, run, tmp};
use arrow_array::{ArrayRef, RecordBatch};
use arrow_schema::{Field, Schema};
use parquet::basic::Compression;
use std::path::Path;
use std::sync::Arc;

/// The records of [`ar1_csv`] as (run, value) pairs.
fn records() -> (Vec<u64>, Vec<f64>) {
    ar1_csv(1.0)
        .lines()
        .skip(1)
        .map(|l| {
            let (r, x) = l.split_once(',').unwrap();
            (r.parse::<u64>().unwrap(), x.parse::<f64>().unwrap())
        })
        .unzip()
}

fn write(path: &Path, run: ArrayRef, u: ArrayRef, compression: Compression, dictionary: bool) {
    let schema = Arc::new(Schema::new(vec![
        Field::new("run_index", run.data_type().clone(), false),
        Field::new("u", u.data_type().clone(), false),
    ]));
    let batch = RecordBatch::try_new(schema.clone(), vec![run, u]).unwrap();
    let props = parquet::file::properties::WriterProperties::builder()
        .set_compression(compression)
        .set_dictionary_enabled(dictionary)
        .build();
    let f = std::fs::File::create(path).unwrap();
    let mut w = parquet::arrow::ArrowWriter::try_new(f, schema, Some(props)).unwrap();
    w.write(&batch).unwrap();
    w.close().unwrap();
}

fn args(file: &str) -> Vec<&str> {
    vec![
        "check-series",
        file,
        "--column",
        "u",
        "--component",
        "u",
        "--fs",
        "50",
        "--speed",
        "45",
        "--length",
        "150",
        "--sigma",
        "1",
        "--nperseg",
        "256",
    ]
}

/// Item 18: lz4, gzip and brotli Parquet, Float16, dictionary-encoded run and series
/// columns and a Parquet file named `.csv` are all read (each gives the verdict of the
/// plain file); zstd is refused in one line naming the codec.
#[test]
fn hostile_check_series_reads_what_other_tools_write() {
    use arrow_array::types::Float16Type;
    use arrow_array::ArrowPrimitiveType;
    type F16 = <Float16Type as ArrowPrimitiveType>::Native;
    let dir = tmp("codecs");
    let (runs, u) = records();
    let run_col = || Arc::new(arrow_array::UInt64Array::from(runs.clone())) as ArrayRef;
    let u_col = || Arc::new(arrow_array::Float64Array::from(u.clone())) as ArrayRef;
    let plain = dir.join("plain.parquet");
    write(&plain, run_col(), u_col(), Compression::UNCOMPRESSED, false);
    let want = run(&args(plain.to_str().unwrap()));
    assert!(want.code == 0 || want.code == 1, "{want:?}");
    let mut failures = vec![];
    let mut files = vec![];
    for (name, c) in [
        ("lz4", Compression::LZ4_RAW),
        ("lz4-hadoop", Compression::LZ4),
        ("gzip", Compression::GZIP(Default::default())),
        ("brotli", Compression::BROTLI(Default::default())),
    ] {
        let p = dir.join(format!("{name}.parquet"));
        write(&p, run_col(), u_col(), c, false);
        files.push((name.to_string(), p));
    }
    let p = dir.join("dictionary.parquet");
    let labels: Vec<String> = runs.iter().map(|r| format!("run{r}")).collect();
    let dict_run: arrow_array::DictionaryArray<arrow_array::types::Int32Type> =
        labels.iter().map(String::as_str).collect();
    let keys = arrow_array::Int32Array::from((0..u.len() as i32).collect::<Vec<_>>());
    let dict_u = arrow_array::DictionaryArray::try_new(keys, u_col()).unwrap();
    write(
        &p,
        Arc::new(dict_run),
        Arc::new(dict_u),
        Compression::SNAPPY,
        true,
    );
    files.push(("dictionary run and series".into(), p));
    let p = dir.join("records.csv");
    write(&p, run_col(), u_col(), Compression::SNAPPY, false);
    files.push(("Parquet named .csv".into(), p));
    for (name, p) in &files {
        let r = run(&args(p.to_str().unwrap()));
        if (r.code, &r.stdout.lines().last()) != (want.code, &want.stdout.lines().last()) {
            failures.push(format!(
                "{name}: exit {} {:?}, plain file {}",
                r.code, r.stderr, want.code
            ));
        }
    }
    // Float16: read (its rounding changes the numbers, not the reading).
    let p = dir.join("f16.parquet");
    let h: arrow_array::Float16Array = u.iter().map(|&x| F16::from_f64(x)).collect();
    write(&p, run_col(), Arc::new(h), Compression::SNAPPY, false);
    let r = run(&args(p.to_str().unwrap()));
    if !(r.code == 0 || r.code == 1) {
        failures.push(format!("Float16: {r:?}"));
    }
    let zstd = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/zstd_records.parquet"
    );
    let r = run(&args(zstd));
    failures.extend(r.expect_refusal("zstd"));
    if !r.stderr.contains("ZSTD") && !r.stderr.contains("zstd") {
        failures.push(format!("zstd: the codec is not named: {:?}", r.stderr));
    }
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Cosmetic: duplicate CSV column names are refused (not the first one taken silently),
/// and NUL bytes of a column name never reach stderr raw.
#[test]
fn hostile_csv_duplicate_and_nul_column_names() {
    let dir = tmp("csv-names");
    let dup = dir.join("dup.csv");
    std::fs::write(
        &dup,
        ar1_csv(1.0)
            .replacen("run_index,u", "run_index,u,u", 1)
            .replace('\n', ",0\n")
            .replacen("run_index,u,u,0", "run_index,u,u", 1),
    )
    .unwrap();
    let mut failures = vec![];
    failures.extend(run(&args(dup.to_str().unwrap())).expect_refusal("duplicate column u"));
    let nul = dir.join("nul.csv");
    std::fs::write(&nul, "run_index,x\0y\n0,1\n").unwrap();
    let r = run(&args(nul.to_str().unwrap()));
    failures.extend(r.expect_refusal("NUL in a column name"));
    if r.stderr.contains('\0') {
        failures.push("NUL bytes on stderr".into());
    }
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Item 19: settings that would be ignored are refused by their presence, also when
/// they equal the default.
#[test]
fn hostile_ignored_settings_refused_by_presence() {
    use super::hostile_io::{tiny_spec, OLOOP2};
    let dir = tmp("presence");
    let trim = run(&["trim", "--json"]);
    assert_eq!(trim.code, 0);
    std::fs::write(dir.join("trim.json"), &trim.stdout).unwrap();
    let with = |turb: &str| tiny_spec(1, turb);
    let cases: Vec<(&str, String)> = vec![
        (
            "cs25-design with sigma_u = 1.0",
            with("preset = \"cs25-design\"\nspectrum = \"von-karman\"\nsigma_u = 1.0"),
        ),
        (
            "none with rotational",
            with("preset = \"none\"\nrotational = false"),
        ),
        (
            "none with spectrum",
            with("preset = \"none\"\nspectrum = \"dryden\""),
        ),
        (
            "none with start",
            with("preset = \"none\"\nstart = \"stationary\""),
        ),
        (
            "oloop2 with length_convention",
            with(&format!("{OLOOP2}\nlength_convention = \"mil-hdbk-1797\"")),
        ),
        (
            "initial with speed = 45.0",
            with(OLOOP2).replace(
                "speed = 45.0\naltitude = 609.6\n",
                "initial = \"trim.json\"\nspeed = 45.0\n",
            ),
        ),
    ];
    let mut failures = vec![];
    for (i, (what, text)) in cases.iter().enumerate() {
        let p = dir.join(format!("c{i}.toml"));
        std::fs::write(&p, text).unwrap();
        failures.extend(run(&["run", p.to_str().unwrap(), "--dry-run"]).expect_refusal(what));
    }
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Cosmetic (slurm): --cpus-per-task beyond the threads a run takes, and a
/// SLURM_CPUS_PER_TASK that is not a CPU count, are refused; the printed submit line
/// quotes its paths.
#[test]
fn hostile_slurm_settings() {
    use super::hostile_io::{bin, tiny_spec, OLOOP2};
    let dir = tmp("slurm");
    let spec = dir.join("tiny.toml");
    std::fs::write(&spec, tiny_spec(1, OLOOP2)).unwrap();
    let (spec, out) = (spec.to_str().unwrap(), dir.join("ab"));
    let out = out.to_str().unwrap();
    let mut failures = vec![];
    failures.extend(
        run(&[
            "slurm",
            spec,
            "--out",
            out,
            "--tasks",
            "2",
            "--cpus-per-task",
            "100000",
        ])
        .expect_refusal("--cpus-per-task 100000"),
    );
    for v in ["abc", "0"] {
        let o = std::process::Command::new(bin())
            .args(["run", spec, "--out", &format!("{out}-{v}"), "--quiet"])
            .env("SLURM_CPUS_PER_TASK", v)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        if o.status.code() != Some(2) || err.lines().count() != 1 {
            failures.push(format!(
                "SLURM_CPUS_PER_TASK={v}: {:?} {err:?}",
                o.status.code()
            ));
        }
    }
    let r = run(&["slurm", spec, "--out", out, "--tasks", "2"]);
    let line = r
        .stdout
        .lines()
        .find(|l| l.starts_with("submit with:"))
        .unwrap_or("");
    if !line.contains(&format!("'{out}/slurm/run.sbatch'")) {
        failures.push(format!("submit line not quoted: {line:?} ({r:?})"));
    }
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
