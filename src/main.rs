//! `beaver-mc`: command-line front end of the beaver-mc library.

mod cli;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Monte-Carlo Dryden-turbulence engine around the nonlinear FDC DHC-2 Beaver.
///
/// Units: SI and radians everywhere (V m/s, H m, angles rad, rates rad/s); engine
/// speed in RPM and manifold pressure in inch Hg, as the FDC model defines them.
#[derive(Parser)]
#[command(name = "beaver-mc", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Exact steady-flight trim (ACTRIM's job): wings-level, zero-sideslip or turning.
    Trim(cli::trim::TrimArgs),
    /// Trim, linearise (A, B, C, D) and identify the classical modes (ACLIN's job).
    Linearize(cli::trim::LinArgs),
    /// One run (OLOOP1/OLOOP2): trim, integrate through Dryden turbulence and/or open-loop
    /// inputs, write a Parquet time series and print a summary.
    Simulate(Box<cli::simulate::SimArgs>),
    /// A campaign: the grid of a TOML file x replicates, in parallel blocks, to a Parquet
    /// dataset. Exit status 0 when every run completed, 1 when some did not (their
    /// status is in runs/), 2 on a bad spec, 130 when interrupted.
    Run(cli::run::RunArgs),
    /// Ensemble statistics of a dataset against Dryden theory: writes DIR/stats/ and a
    /// verdict table; exit status 0 when every applicable verdict passes, 1 otherwise.
    Analyze(cli::analyze::AnalyzeArgs),
    /// Plots (PNG and SVG) and an index.html of a dataset: ensemble PSD vs theory with
    /// the 99 % band per channel and cell, response PSD vs the linear prediction,
    /// variance ratio vs every factor that varies between cells, the verdict table.
    Report(cli::report::ReportArgs),
    /// A campaign as a Slurm job array: writes DIR/slurm/run.sbatch (task i of N runs
    /// shard i/N into the shared dataset) and analyze.sbatch (dependent on the array);
    /// `--submit` submits both and prints their job ids.
    Slurm(cli::slurm::SlurmArgs),
    /// Frequency response (Bode plot) of the linear model at an operating point: an input
    /// (control, engine, wind or gust) to states of the lon, lat or full model.
    Bode(cli::bode::BodeArgs),
    /// Check a dataset's integrity: every committed part's size and SHA-256 against its
    /// block's marker, the numerics version, uncommitted parts among the committed ones.
    /// Exit status 0 intact, 1 damaged (each problem named), 2 not a dataset.
    Verify(cli::verify::VerifyArgs),
    /// Judge turbulence records made elsewhere (Parquet or CSV, one row per sample, a
    /// run column) against the expected Welch estimate of sampled Dryden theory, with
    /// the statistics of `analyze`. Exit status 0 when every verdict passes, 1
    /// otherwise, 2 on bad input.
    CheckSeries(Box<cli::check_series::CheckSeriesArgs>),
}

/// A closed standard output (`beaver-mc analyze DIR | head -1`) ends the program
/// quietly, as other Unix tools end: by SIGPIPE's default action (the shell reports
/// status 141), never by a panic of `println!`. Rust starts programs with SIGPIPE
/// ignored, so the default is restored here, before anything is written.
fn restore_default_sigpipe() {
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to its default at start-up, before any
    // other thread exists, has no memory-safety preconditions.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// Exit status of a failure: 3 when reading or writing a file failed (disk full,
/// permission denied: the input was fine, and `--resume` completes the campaign once the
/// cause is gone), 2 for everything else — bad input: flags, specs, a damaged or foreign
/// dataset. The library's error decides by its [`beaver_mc::Error::kind`]; an error of
/// the CLI's own is an I/O failure when an [`std::io::Error`] is among its causes. A full
/// device is an I/O failure wherever its message was wrapped (a Parquet writer reports it
/// as text): ENOSPC and EDQUOT are found by their OS message too.
fn exit_status(e: &anyhow::Error) -> u8 {
    let io = match e.chain().find_map(|c| c.downcast_ref::<beaver_mc::Error>()) {
        Some(lib) => lib.kind() == beaver_mc::ErrorKind::Io,
        None => e
            .chain()
            .any(|c| c.downcast_ref::<std::io::Error>().is_some()),
    } || e.chain().any(|c| device_full(&c.to_string()));
    if io {
        3
    } else {
        2
    }
}

/// Does the message carry the OS's text for a full device or quota (ENOSPC, EDQUOT)?
fn device_full(message: &str) -> bool {
    [libc::ENOSPC, libc::EDQUOT].iter().any(|&code| {
        let os = std::io::Error::from_raw_os_error(code).to_string();
        message.contains(&os)
    })
}

/// A command-line error of clap in one line: its first line, the items of a list that
/// follows it (missing arguments), without clap's usage, tips and advice lines; then
/// where to look for more.
fn clap_one_line(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let mut lines = text.lines();
    let first = lines
        .next()
        .unwrap_or_default()
        .trim()
        .trim_start_matches("error:")
        .trim()
        .to_string();
    let items: Vec<&str> = lines
        .take_while(|l| !l.trim().is_empty())
        .filter(|l| l.starts_with(' '))
        .map(str::trim)
        .collect();
    let mut line = first;
    // A negative number taken for a flag: say what it is.
    if let Some(arg) = line
        .strip_prefix("unexpected argument '")
        .and_then(|r| r.split('\'').next())
    {
        if arg.len() > 1 && arg[1..].starts_with(|c: char| c.is_ascii_digit() || c == '.') {
            line = format!("{line}: a negative number is not accepted there");
        }
    }
    if !items.is_empty() {
        line = format!("{} {}", line.trim_end_matches(':'), items.join(", "));
        if !line.contains(':') {
            line = line.replacen("provided ", "provided: ", 1);
        }
    }
    let args: Vec<String> = std::env::args().skip(1).take(1).collect();
    let cmd = args
        .first()
        .filter(|a| !a.starts_with('-'))
        .map_or(String::new(), |a| format!("{a} "));
    format!("{line} (beaver-mc {cmd}--help lists what is expected)")
}

/// The error and its causes as one line: a cause already spelled by the message before
/// it is not repeated, the library's errors carry the CLI's advice
/// ([`cli::advice::message`]), and the line is cut at 500 characters (a parser may quote
/// a whole malformed input).
fn one_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = match cause.downcast_ref::<beaver_mc::Error>() {
            Some(lib) => cli::advice::message(lib),
            None => cause.to_string(),
        };
        let text = text.replace(['\n', '\r'], " ");
        if line.contains(text.trim()) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(text.trim());
    }
    one_line_text(&line)
}

/// `text` on one line: control characters (NUL bytes of a hostile input too) shown as
/// `\u{..}` escapes, runs of white space as one space, cut at 500 characters.
fn one_line_text(text: &str) -> String {
    let shown: String = text
        .chars()
        .map(|c| {
            if c.is_control() && !c.is_whitespace() {
                c.escape_unicode().to_string()
            } else {
                c.to_string()
            }
        })
        .collect();
    let line: String = shown.split_whitespace().collect::<Vec<_>>().join(" ");
    if line.chars().count() > 500 {
        let cut: String = line.chars().take(500).collect();
        format!("{cut} …")
    } else {
        line
    }
}

fn main() -> ExitCode {
    restore_default_sigpipe();
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            use clap::error::ErrorKind;
            // Help and version are asked for (exit 0, the text lost on a full device);
            // help shown for a missing subcommand is clap's.
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) {
                let _ = e.print();
                return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
            }
            cli::write_stderr(format_args!(
                "error: {}\n",
                one_line_text(&clap_one_line(&e))
            ));
            return ExitCode::from(2);
        }
    };
    let result = match &cli.command {
        Command::Trim(a) => cli::trim::run_trim(a).map(|_| 0),
        Command::Linearize(a) => cli::trim::run_linearize(a).map(|_| 0),
        Command::Simulate(a) => cli::simulate::run_simulate(a).map(|ok| if ok { 0 } else { 1 }),
        Command::Run(a) => cli::run::run_run(a),
        Command::Analyze(a) => cli::analyze::run_analyze(a),
        Command::Report(a) => cli::report::run_report(a),
        Command::Slurm(a) => cli::slurm::run_slurm(a),
        Command::Verify(a) => cli::verify::run_verify(a),
        Command::Bode(a) => cli::bode::run_bode(a).map(|_| 0),
        Command::CheckSeries(a) => cli::check_series::run_check_series(a),
    };
    // Whatever is still buffered must reach standard output (a full device: exit 3).
    let result = result.and_then(|code| {
        use std::io::Write;
        std::io::stdout()
            .flush()
            .map_err(|e| anyhow::Error::new(e).context("writing standard output"))?;
        Ok(code)
    });
    match result {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            cli::write_stderr(format_args!("error: {}\n", one_line(&e)));
            ExitCode::from(exit_status(&e))
        }
    }
}
