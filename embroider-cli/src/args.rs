//! Command-line arguments (clap derive) and their translation into library parameters, in
//! one place: [`ConvertArgs::params`].

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use embroider_cli::{Palette, PipelineParams};
use embroider_color::{BUILTIN_CATALOGUES, Catalogue, read_palette_path};

/// A mistake in the command line: exit code 2.
#[derive(Debug)]
pub struct UsageError(pub String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

/// A usage error as an `anyhow::Error`.
pub fn usage(msg: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(UsageError(msg.into()))
}

/// Turn an image, region outlines and direction strokes (a Labelme JSON file) into machine
/// embroidery files (Liu et al., "Directionality-Aware Design of Embroidery Patterns").
#[derive(Debug, Parser)]
#[command(name = "embroider", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Convert a Labelme design (JSON with its image) into embroidery files.
    Convert(ConvertArgs),
    /// Generate a built-in two-region design and convert it (writes JSON, image, DST, PES
    /// and a preview).
    Demo(DemoArgs),
    /// Summarise an embroidery file (.dst, .exp, .pes, .jef) or a Labelme design (.json).
    Inspect(InspectArgs),
    /// List the built-in thread charts.
    Palettes(PalettesArgs),
    /// Open a design in a local page: see the stitches over the image, move the
    /// direction/density slider, edit strokes and outlines, save, download machine files.
    Serve(ServeArgs),
}

/// Arguments of `convert`.
#[derive(Debug, Args)]
pub struct ConvertArgs {
    /// The Labelme JSON file (regions `region-N`, strokes `direction-N`, and the image).
    pub design: PathBuf,
    /// Output embroidery file; the format follows the extension (.dst, .exp, .pes, .jef).
    /// Repeat for several formats.
    #[arg(short = 'o', long = "output", required = true)]
    pub outputs: Vec<PathBuf>,
    /// Write a PNG preview of the stitches.
    #[arg(long)]
    pub preview: Option<PathBuf>,
    /// Write the image (cropped to the regions) and the PNG preview side by side.
    #[arg(long, value_name = "FILE.png")]
    pub preview_compare: Option<PathBuf>,
    /// Write an SVG preview of the stitches.
    #[arg(long)]
    pub svg: Option<PathBuf>,
    /// Write the quality report as JSON.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Longest side of the design, in mm.
    #[arg(long, default_value_t = 100.0, allow_negative_numbers = true)]
    pub size_mm: f64,
    /// Thread width, in mm (background line spacing).
    #[arg(long, default_value_t = embroider_core::DEFAULT_THREAD_WIDTH_MM, allow_negative_numbers = true)]
    pub thread_mm: f64,
    /// Regulariser slider, 0 (direction) to 1 (density); default 0.5 (the paper's weights are
    /// 1/6).
    #[arg(long, allow_negative_numbers = true)]
    pub trade_off: Option<f64>,
    /// Threads: a built-in chart (`embroider palettes` lists them), exact (the image's
    /// colours), or a palette file (.gpl, .csv).
    #[arg(long, default_value = embroider_cli::DEFAULT_PALETTE)]
    pub palette: String,
    /// Most distinct threads in the design.
    #[arg(long, default_value_t = 10)]
    pub max_threads: usize,
    /// Angle between background lines and the direction field, in degrees.
    #[arg(long, default_value_t = 90.0, allow_negative_numbers = true)]
    pub background_angle: f64,
    /// Cut connectors longer than this, in mm (tie off, trim, start again); 0 never cuts.
    #[arg(long, default_value_t = embroider_cli::MAX_CONNECTOR_MM, allow_negative_numbers = true)]
    pub max_connector_mm: f64,
    /// Where foreground lines end on the outline, turn from one line's end into another's
    /// at most this far away, in mm, so both are sewn once; 0 sews them out and back.
    #[arg(long, default_value_t = embroider_stitch::TURN_REACH_MM, allow_negative_numbers = true)]
    pub turn_reach_mm: f64,
    /// No progress and no summary.
    #[arg(short, long)]
    pub quiet: bool,
    /// Print the quality report as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Folder to write into (created if missing).
    #[arg(long, default_value = "demo")]
    pub out: PathBuf,
    /// Longest side of the design, in mm.
    #[arg(long, default_value_t = 100.0, allow_negative_numbers = true)]
    pub size_mm: f64,
    /// No progress and no summary.
    #[arg(short, long)]
    pub quiet: bool,
}

/// Arguments of `inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The file.
    pub file: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `serve`.
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// The Labelme JSON file; the page's Save writes it back (keeping DESIGN.json.bak).
    pub design: PathBuf,
    /// Port on 127.0.0.1; 0 picks a free one.
    #[arg(long, default_value_t = 0)]
    pub port: u16,
    /// Open the page in the default browser.
    #[arg(long)]
    pub open: bool,
    /// Longest side of the design, in mm (the page can change it).
    #[arg(long, default_value_t = 100.0, allow_negative_numbers = true)]
    pub size_mm: f64,
    /// Threads: a built-in chart or exact (the page can change it).
    #[arg(long, default_value = embroider_cli::DEFAULT_PALETTE)]
    pub palette: String,
    /// No hints on stderr (the URL is still printed on stdout).
    #[arg(short, long)]
    pub quiet: bool,
}

impl ServeArgs {
    /// The options the design opens with, validated.
    pub fn params(&self) -> anyhow::Result<PipelineParams> {
        let palette = match self.palette.as_str() {
            "exact" => Palette::Exact,
            name if Catalogue::builtin(name).is_some() => Palette::Builtin(name.to_owned()),
            other => {
                return Err(usage(format!(
                    "{other}: serve takes a built-in chart ({}) or exact",
                    BUILTIN_CATALOGUES.join(", ")
                )));
            }
        };
        let params = PipelineParams::default()
            .with_size_mm(self.size_mm)
            .with_palette(palette);
        validate(&params, &self.design.display().to_string())?;
        Ok(params)
    }
}

/// Arguments of `palettes`.
#[derive(Debug, Args)]
pub struct PalettesArgs {
    /// Print JSON (with every thread).
    #[arg(long)]
    pub json: bool,
}

/// Parses the command line. Help and version go to stdout (exit 0); a usage error prints
/// one line on stderr (exit 2).
pub fn parse() -> Result<Cli, ExitCode> {
    match Cli::try_parse() {
        Ok(cli) => Ok(cli),
        Err(e) => match e.kind() {
            clap::error::ErrorKind::DisplayHelp
            | clap::error::ErrorKind::DisplayVersion
            | clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
                // A closed pipe (`embroider --help | head -1`) ends quietly, as for data;
                // any other failure (a full disk) is reported.
                match e.print() {
                    Err(io) if io.kind() != std::io::ErrorKind::BrokenPipe => {
                        let _ = writeln!(
                            std::io::stderr(),
                            "embroider: {}",
                            crate::output::StdoutError(io)
                        );
                        Err(ExitCode::FAILURE)
                    }
                    _ => Err(ExitCode::SUCCESS),
                }
            }
            _ => {
                // clap's message spans lines; keep its first sentence (and what a trailing
                // colon introduces) on one line.
                let text = e.render().to_string();
                let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
                let mut first = lines
                    .next()
                    .unwrap_or("invalid arguments")
                    .trim_start_matches("error: ")
                    .to_owned();
                if first.ends_with(':')
                    && let Some(next) = lines.next()
                {
                    first = format!("{first} {next}");
                }
                // Nothing more can be reported when stderr itself is closed.
                let _ = writeln!(
                    std::io::stderr(),
                    "embroider: {first} (see embroider --help)"
                );
                Err(ExitCode::from(2))
            }
        },
    }
}

impl ConvertArgs {
    /// The library parameters these arguments ask for, validated (a bad value is a usage
    /// error naming the option).
    pub fn params(&self) -> anyhow::Result<PipelineParams> {
        let palette = match self.palette.as_str() {
            "exact" => Palette::Exact,
            name if Catalogue::builtin(name).is_some() => Palette::Builtin(name.to_owned()),
            path => Palette::Custom(read_palette(path)?),
        };
        let defaults = PipelineParams::default();
        let trade_off = self.trade_off.unwrap_or(defaults.trade_off);
        let params = defaults
            .with_size_mm(self.size_mm)
            .with_thread_mm(self.thread_mm)
            .with_trade_off(trade_off)
            .with_palette(palette)
            .with_max_threads(self.max_threads)
            .with_background_angle_deg(self.background_angle)
            .with_max_connector_mm(self.max_connector_mm)
            .with_turn_reach_mm(self.turn_reach_mm);
        validate(&params, &self.design.display().to_string())?;
        Ok(params)
    }
}

impl ConvertArgs {
    /// The palette file `--palette` names, if it names one (not a built-in chart or `exact`).
    pub fn palette_file(&self) -> Option<&std::path::Path> {
        match self.palette.as_str() {
            "exact" => None,
            name if Catalogue::builtin(name).is_some() => None,
            path => Some(std::path::Path::new(path)),
        }
    }
}

impl DemoArgs {
    /// The library parameters of the demo: the defaults at `--size-mm`, validated.
    pub fn params(&self) -> anyhow::Result<PipelineParams> {
        let params = PipelineParams::default().with_size_mm(self.size_mm);
        validate(&params, &self.out.display().to_string())?;
        Ok(params)
    }
}

/// Rejects NaN, zero, negative and absurd values as a usage error naming `file`.
fn validate(params: &PipelineParams, file: &str) -> anyhow::Result<()> {
    params.validate().map_err(|e| usage(format!("{file}: {e}")))
}

fn read_palette(path: &str) -> anyhow::Result<Catalogue> {
    let p = std::path::Path::new(path);
    if !p.exists() {
        return Err(usage(format!(
            "{path}: --palette must be a built-in chart ({}), exact or an existing palette file",
            BUILTIN_CATALOGUES.join(", ")
        )));
    }
    // A FIFO or a device would block or never end: only a regular file of bounded size.
    crate::output::check_input(p, crate::output::MAX_PALETTE_BYTES, "a palette file")?;
    // The palette errors name the file already.
    Ok(read_palette_path(p)?)
}
