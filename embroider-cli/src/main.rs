//! The `embroider` command-line tool. Subcommands arrive with the pipeline.

fn main() -> std::process::ExitCode {
    eprintln!("embroider: no subcommands yet; see README.md");
    std::process::ExitCode::from(2)
}
