//! `linematch`: the command-line front end. Glue over the `scan` library: parse
//! arguments, call the core, report progress, map errors to exit codes
//! (2 = bad input, 1 = anything else).

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            let bad_input = e.chain().any(|c| {
                c.downcast_ref::<scan::Error>()
                    .is_some_and(scan::Error::is_bad_input)
                    || c.downcast_ref::<inspect::Error>()
                        .is_some_and(inspect::Error::is_bad_input)
                    || c.downcast_ref::<calib::Error>()
                        .is_some_and(calib::Error::is_bad_input)
                    // A results database that cannot be written (unreachable,
                    // locked, read-only) is reported as exit 2 after the files.
                    || c.downcast_ref::<results::Error>().is_some()
            });
            ExitCode::from(if bad_input { 2 } else { 1 })
        }
    }
}
