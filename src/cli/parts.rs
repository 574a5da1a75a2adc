//! `trainsweep parts`: the fastest realistic train per material, built from a catalogue of
//! real parts, with its parts list, pressure window and sensitivity.
//!
//! For each material (default: all seven) and placement (default: both) it searches every
//! tube x cylinder x pinion (+ rack) combination of the catalogue (default: the embedded
//! `data/catalogue.toml`; `--catalogue FILE` reads TOML or CSV), keeps the faster placement
//! per material, and prints a summary table, then for each material the handout's item-5
//! table of the realistic train, its parts list and its robustness. `--json` prints one JSON
//! object instead. `DIR/parts.md` and `DIR/parts.json` hold the same. Progress goes to stderr.
//!
//! Exit codes: 0 every material has a feasible realistic train, 1 some have none (the report
//! says why), 2 bad input.

use std::process::ExitCode;

use trainsweep::pipeline::{self, PartsConfig};

use super::flags::{Out, Quiet};

/// Flags of `trainsweep parts`: the stage's config, and how to show its report.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Writes DIR/parts.md (summary, parts lists, robustness) and DIR/parts.json (the --json object).

Exit codes: 0 every material searched has a feasible realistic train, 1 some have none, \
2 bad input.")]
pub struct Args {
    #[command(flatten)]
    config: PartsConfig,

    #[command(flatten)]
    out: Out,

    /// Print one JSON object on stdout instead of the human report.
    #[arg(long)]
    json: bool,

    #[command(flatten)]
    quiet: Quiet,
}

/// Runs `trainsweep parts`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let obs = args.quiet.observer("parts")?;
    let result = pipeline::parts(&args.config, &obs)?;
    obs.signals.exit_on_next();
    let out = args.out.dir("parts");
    result.write(&out)?;
    let text = if args.json {
        format!("{}\n", serde_json::to_string_pretty(&result.json())?)
    } else {
        format!(
            "{}\nwrote {}, {}\n",
            result.text(),
            out.join("parts.md").display(),
            out.join("parts.json").display()
        )
    };
    super::print_stdout(&text)?;
    Ok(super::answer(result.success()))
}
