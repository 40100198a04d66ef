//! Writing to the standard streams the way a Unix tool does when its reader goes away.
//!
//! Rust ignores SIGPIPE, so a write to a closed pipe returns EPIPE, and `println!` turns
//! that into a panic ("failed printing to stdout: Broken pipe", exit 101 with a backtrace).
//! The commands write through these functions instead:
//!
//! - [`print`] (stdout, the command's result: a table, CSV) returns [`StdoutError::Closed`]
//!   when the reader has gone (`penumbra probe ... | head -1`); the command stops there and
//!   the process exits 0, quietly, as `head` expects. Any other error (a full disk behind
//!   `> file`) is a real failure, reported with its cause.
//! - [`eprint`] (stderr: progress, warnings, the summary, errors) ignores every error: a
//!   closed or broken stderr loses the diagnostics and nothing else, so a render whose
//!   progress pipe closes still writes its image.

use std::io::{self, Write};

/// Why the result could not be written to stdout.
#[derive(Debug, thiserror::Error)]
pub enum StdoutError {
    /// The reader closed the pipe (EPIPE): not a failure; the caller stops quietly.
    #[error("standard output was closed by its reader")]
    Closed,
    /// Any other write error.
    #[error("cannot write to standard output: {0}")]
    Io(#[source] io::Error),
}

/// Writes `text` to stdout whole and flushes it. Errors: [`StdoutError::Closed`] when the
/// pipe's reader has gone, [`StdoutError::Io`] for any other failure.
pub fn print(text: &str) -> Result<(), StdoutError> {
    let mut out = io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .map_err(|e| match e.kind() {
            io::ErrorKind::BrokenPipe => StdoutError::Closed,
            _ => StdoutError::Io(e),
        })
}

/// Writes `text` to stderr, ignoring any error (a closed pipe included): diagnostics are
/// lost, the work goes on.
pub fn eprint(text: &str) {
    let mut err = io::stderr().lock();
    let _ = err.write_all(text.as_bytes()).and_then(|()| err.flush());
}

/// [`eprint`] of `line` and a newline.
pub fn eprintln(line: &str) {
    eprint(&format!("{line}\n"));
}

/// Whether `e` (or an error in its chain) is [`StdoutError::Closed`]: the command stopped
/// because its reader went away, which the CLI treats as success.
pub fn is_closed_stdout(e: &(dyn std::error::Error + 'static)) -> bool {
    let mut cur = Some(e);
    while let Some(e) = cur {
        if matches!(e.downcast_ref::<StdoutError>(), Some(StdoutError::Closed)) {
            return true;
        }
        cur = e.source();
    }
    false
}

/// Starts the `log` output the CLI uses: on stderr, `warning: MESSAGE` (`error:`, `info:`,
/// ...), the same style as the CLI's own `error: MESSAGE`, without a timestamp or a module
/// path. The level defaults to warnings and above; `RUST_LOG` changes it. Write errors are
/// ignored, as by [`eprint`]. Calling it twice leaves the first logger in place.
#[cfg(feature = "cli")]
pub fn init_logger() {
    let _ = env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn"))
        .format(|buf, record| {
            let level = match record.level() {
                log::Level::Error => "error",
                log::Level::Warn => "warning",
                log::Level::Info => "info",
                log::Level::Debug => "debug",
                log::Level::Trace => "trace",
            };
            writeln!(buf, "{level}: {}", record.args())
        })
        .try_init();
}
