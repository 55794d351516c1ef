//! The `embroider` command-line tool: see `docs/cli.md`.
//!
//! Exit codes: 0 success, 1 the input could not be processed, 2 usage error. Every failure
//! prints one line, `embroider: <file>: <problem>`, on stderr.

mod args;
mod commands;
mod output;

use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = match args::parse() {
        Ok(cli) => cli,
        Err(code) => return code,
    };
    match commands::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let code = if e.downcast_ref::<args::UsageError>().is_some() {
                2
            } else {
                1
            };
            let line = format!("{e:#}").replace(['\n', '\r'], " ");
            eprintln!("embroider: {line}");
            ExitCode::from(code)
        }
    }
}
