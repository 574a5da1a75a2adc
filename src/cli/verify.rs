//! `trainsweep verify DIR` and `trainsweep summary DIR`: what a dataset directory holds.
//!
//! `verify` checks every chunk of the sweep the directory holds (the spec and model come from
//! the files' footers, or from `--spec`): present and valid (footer, identity, counts, row
//! count and the CRC-32 of the data), missing, or corrupt. Exit 0 only when every chunk is
//! valid, 1 when some are missing or corrupt, 2 when the directory cannot be read or holds a
//! different sweep.
//!
//! `summary` rebuilds the per-material summary from the footers alone (they carry each
//! chunk's counts, whatever rows the files keep), writes `DIR.summary.json` when the dataset
//! is complete, and exits 1 when it is not.

use std::process::ExitCode;

use anyhow::Context;
use trainsweep::pipeline::{self, VerifyConfig};
use trainsweep::sweep::Plan;
use trainsweep::{store, Params};

/// Flags of `trainsweep verify`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Exit codes: 0 every chunk is present and valid, 1 some are missing or corrupt, 2 the directory \
cannot be read or holds a different sweep.")]
pub struct VerifyArgs {
    #[command(flatten)]
    pub dataset: VerifyConfig,

    /// Check footers only, not the data checksums (does not read the files whole).
    #[arg(long)]
    pub quick: bool,

    /// Print the canonical spec the dataset was made with (to resume it) and exit.
    #[arg(long, conflicts_with = "print_model")]
    pub print_spec: bool,

    /// Print the model the dataset was made with (a model file for --model) and exit.
    #[arg(long)]
    pub print_model: bool,

    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Flags of `trainsweep summary`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Writes DIR.summary.json when the dataset is complete.

Exit codes: 0 the dataset is complete, 1 it is not (the counts so far are printed), 2 the \
directory cannot be read or holds a different sweep.")]
pub struct SummaryArgs {
    #[command(flatten)]
    pub dataset: VerifyConfig,

    /// Print the summary as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// `--print-spec`: the canonical spec, with how to resume a dataset made with a model file.
fn spec_text(plan: &Plan, dir: &std::path::Path) -> String {
    let mut text = String::new();
    if plan.params != Params::default() {
        // The spec alone would resume it against the built-in model, and be refused.
        let d = trainsweep::error::shell_quote(&dir.to_string_lossy());
        text.push_str(&format!(
            "# This dataset was made with a model file, not the built-in model: resume it\n\
             # with that model too, for example\n\
             #   trainsweep verify {d} --print-model > model.toml\n\
             #   trainsweep sweep spec.toml --out {d} --resume --model model.toml\n"
        ));
    }
    text.push_str(&plan.spec.to_toml(&plan.params.bounds));
    text
}

/// Runs `trainsweep verify`.
pub fn verify(args: VerifyArgs) -> anyhow::Result<ExitCode> {
    let dir = &args.dataset.dir;
    let ctx = || format!("verify {}", dir.display());
    if args.print_spec || args.print_model {
        let plan = args.dataset.plan("verify").with_context(ctx)?;
        super::print_stdout(&match args.print_spec {
            true => spec_text(&plan, dir),
            false => plan.params.to_toml(),
        })?;
        return Ok(ExitCode::SUCCESS);
    }
    let v = pipeline::verify(&args.dataset, !args.quick).with_context(ctx)?;
    super::print_stdout(&if args.json {
        format!("{}\n", serde_json::to_string_pretty(&v)?)
    } else {
        v.text()
    })?;
    Ok(super::answer(v.complete))
}

/// Runs `trainsweep summary`.
pub fn summary(args: SummaryArgs) -> anyhow::Result<ExitCode> {
    let dir = &args.dataset.dir;
    let ctx = || format!("summary {}", dir.display());
    let (summary, s) = pipeline::rebuild_summary(&args.dataset).with_context(ctx)?;
    let complete = s.complete();
    let text = if args.json {
        format!("{}\n", summary.to_json())
    } else {
        let mut t = summary.table();
        if complete {
            t.push_str(&format!(
                "\nsummary: {}\n",
                store::summary_path(dir).display()
            ));
        }
        t
    };
    super::print_stdout(&text)?;
    if !complete {
        let (valid, missing, corrupt) = s.counts();
        eprintln!(
            "incomplete: the summary covers the {valid} valid chunk files of {} (missing: \
             {missing}, corrupt: {corrupt}; `trainsweep verify {}` lists them)",
            s.states.len(),
            dir.display()
        );
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}
