//! The `penumbra` command line: a thin layer over the library (the arguments in `args`,
//! the commands in `commands`).

mod args;
mod commands;

use std::process::ExitCode;

use clap::Parser;
use penumbra::stdio;

use args::{Cli, Command};
use commands::*;

fn main() -> ExitCode {
    stdio::init_logger();
    let cli = Cli::parse();
    // A signal that ends the process (SIGINT, SIGTERM, SIGHUP, ...) during a write leaves no
    // temporary file behind, whichever command writes (an image, a report, a CSV).
    if let Err(e) = penumbra::files::remove_temporaries_on_signals() {
        stdio::eprintln(&format!("error: cannot watch for signals: {e}"));
        return ExitCode::from(2);
    }
    let r = match cli.command {
        Command::Render(a) => run_render(a),
        Command::Probe(a) => run_probe(a),
        Command::Compare(a) => run_compare(a),
        Command::Scaling(a) => run_scaling(a),
        Command::Stats(a) => match run_stats(a) {
            Ok(true) => Ok(()),
            Ok(false) => return ExitCode::from(1),
            Err(e) => Err(e),
        },
        Command::Stability(a) => run_stability(a),
        Command::Merge(a) => run_merge(a),
        Command::Tiles(a) => run_tiles(a),
        Command::FarmTemplate(a) => run_farm_template(a),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        // The reader of stdout went away (`| head`): stop quietly, as a Unix tool does.
        Err(e) if stdio::is_closed_stdout(e.as_ref()) => ExitCode::SUCCESS,
        Err(e) => {
            stdio::eprintln(&format!("error: {e:#}"));
            ExitCode::from(2)
        }
    }
}
