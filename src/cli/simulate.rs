//! `trainsweep simulate`: one design in, its race out.
//!
//! The flags are the stage's [`SimulateConfig`]: the design comes from `--preset table4`, from
//! `--design FILE.toml`, or from the eight design flags; flags given alongside a preset or file
//! override its values. It is read and checked before anything runs or is written. The report
//! (stdout, or one JSON object with `--json`) and the files in `--out` (trajectory.csv,
//! trajectory.png, trajectory.svg, result.json, design.toml) come from
//! [`trainsweep::pipeline::simulate`].
//!
//! Exit codes: 0 feasible, 1 infeasible (report and files still written), 2 bad input.

use std::process::ExitCode;

use trainsweep::pipeline::{self, SimulateConfig};

use super::flags::Out;

/// Flags of `trainsweep simulate`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
The design comes from --preset, --design or all eight design flags; design flags given with \
--preset or --design override its values.

Writes DIR/trajectory.csv, DIR/trajectory.png, DIR/trajectory.svg, DIR/result.json (the --json \
object) and DIR/design.toml (usable with --design).

Exit codes: 0 feasible design, 1 infeasible design (report and files still written), 2 bad input.")]
pub struct Args {
    #[command(flatten)]
    config: SimulateConfig,
    #[command(flatten)]
    out: Out,
    /// Print one JSON object on stdout instead of the human report.
    #[arg(long)]
    json: bool,
}

/// Runs `trainsweep simulate`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let sim = pipeline::simulate(&args.config)?;
    let files = sim.write(&args.out.dir("simulate"))?;
    let text = if args.json {
        format!("{}\n", serde_json::to_string_pretty(&sim.json)?)
    } else {
        let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
        format!("{}\nwrote {}\n", sim.text(), names.join(", "))
    };
    super::print_stdout(&text)?;
    Ok(super::answer(sim.evaluation.feasible()))
}
