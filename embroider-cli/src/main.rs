//! The `embroider` command-line tool: see `docs/cli.md`.
//!
//! Exit codes: 0 success, 1 the input could not be processed, 2 usage error. Every failure
//! prints one line, `embroider: <file>: <problem>`, on stderr. A closed stdout pipe ends the
//! run quietly with 0, as `embroider palettes | head -1` expects.

mod args;
mod commands;
mod output;

use std::io::Write;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = match args::parse() {
        Ok(cli) => cli,
        Err(code) => return code,
    };
    match commands::run(cli).and_then(|()| Ok(output::flush_stdout()?)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if let Some(out) = e.downcast_ref::<output::StdoutError>()
                && out.0.kind() == std::io::ErrorKind::BrokenPipe
            {
                return ExitCode::SUCCESS;
            }
            let code = if e.downcast_ref::<args::UsageError>().is_some() {
                2
            } else {
                1
            };
            // Nothing more can be reported when stderr itself is closed.
            let _ = writeln!(std::io::stderr(), "embroider: {}", one_line(&e));
            ExitCode::from(code)
        }
    }
}

/// [`embroider_cli::one_line`] of an `anyhow` error (its context layers are causes).
fn one_line(e: &anyhow::Error) -> String {
    embroider_cli::one_line(e.as_ref())
}

#[cfg(test)]
mod tests {
    use super::one_line;

    #[test]
    fn context_layers_are_causes() {
        let io = std::io::Error::other("disk on fire");
        let e = anyhow::Error::new(io).context("out.dst: cannot write");
        assert_eq!(one_line(&e), "out.dst: cannot write: disk on fire");
    }
}
