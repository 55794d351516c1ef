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

/// The error and its causes on one line, each cause once: many library errors already quote
/// their source in their own message, so a cause whose text is already there is skipped.
fn one_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    let line = line.replace(['\n', '\r'], " ");
    // A last guard: the messages quote user values already shortened, but never print an
    // unbounded line.
    embroider_fields::internals::shorten_to(&line, 2000).into_owned()
}

#[cfg(test)]
mod tests {
    use super::one_line;

    #[test]
    fn each_cause_is_printed_once() {
        // A library error that quotes its source and also returns it from `source()`.
        let io = std::io::Error::from(std::io::ErrorKind::IsADirectory);
        let e = embroider_color::Error::PaletteIo {
            file: "p.csv".into(),
            source: io,
        };
        let line = one_line(&anyhow::Error::new(e).context("threads"));
        assert_eq!(line.matches("directory").count(), 1, "{line}");
        assert!(
            line.starts_with("threads: cannot read palette p.csv: "),
            "{line}"
        );
    }

    #[test]
    fn causes_not_yet_quoted_are_kept() {
        let io = std::io::Error::other("disk on fire");
        let e = anyhow::Error::new(io).context("out.dst: cannot write");
        assert_eq!(one_line(&e), "out.dst: cannot write: disk on fire");
    }
}
