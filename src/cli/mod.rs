//! Command-line layer: parse, call the library, print. No physics here.
//!
//! Output goes through [`outln!`]/[`out!`]: a failed write to standard output (a full
//! device) is an I/O error (exit status 3), never a panic. Diagnostics on standard error
//! go through [`errln!`], which drops a failed write: a full log device must neither
//! stop a campaign nor change its outcome.

/// Write formatted text to standard output, returning an I/O error from the enclosing
/// function when the write fails.
macro_rules! out {
    ($($t:tt)*) => {
        $crate::cli::write_stdout(format_args!($($t)*))?
    };
}

/// [`out!`] with a newline.
macro_rules! outln {
    () => {
        $crate::cli::write_stdout(format_args!("\n"))?
    };
    ($($t:tt)*) => {
        $crate::cli::write_stdout(format_args!("{}\n", format_args!($($t)*)))?
    };
}

/// A line on standard error; a failed write is dropped.
macro_rules! errln {
    ($($t:tt)*) => {
        $crate::cli::write_stderr(format_args!("{}\n", format_args!($($t)*)))
    };
}

pub mod advice;
pub mod analyze;
pub mod bode;
pub mod check_series;
pub mod oppoint;
pub mod report;
pub mod run;
pub mod simulate;
pub mod slurm;
pub mod trim;
pub mod verify;

/// Write to standard output; the error names it (an `std::io::Error` in the chain: exit
/// status 3).
pub fn write_stdout(args: std::fmt::Arguments) -> anyhow::Result<()> {
    use std::io::Write;
    std::io::stdout()
        .lock()
        .write_fmt(args)
        .map_err(|e| anyhow::Error::new(e).context("writing standard output"))
}

/// Write to standard error, dropping a failure (nothing is left to tell it to).
pub fn write_stderr(args: std::fmt::Arguments) {
    use std::io::Write;
    let _ = std::io::stderr().lock().write_fmt(args);
}
