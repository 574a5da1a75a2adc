//! `trainsweep refine DATASET`: polish a sweep's best candidates to the fastest feasible train
//! of every material and placement, prove each optimum locally, and compare with the sweep and
//! with the handout's recipe.
//!
//! Flags become validated [`RefineOptions`] first; then the candidates are streamed from the
//! dataset, refined ([`trainsweep::refine::refine`]), and every file is written to `--out`
//! before anything is printed. The model and the RK4 step are the sweep's own (from the
//! dataset's footer) unless `--model` or `--dt` say otherwise.
//!
//! Exit codes: 0 a winner was found and every optimum passed its local check, 1 the job ran but
//! no material has a feasible design or a local check failed (report and files still
//! written), 2 bad input.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context as _;
use trainsweep::refine::{self, output, CheckOptions, Method as LibMethod, RefineOptions};
use trainsweep::{record, report, Params, SimOptions};

/// The optimiser's treatment of the pressure, as spelled on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Method {
    /// Largest admissible pressure by root find; Nelder-Mead on the other five variables.
    Reduced,
    /// Nelder-Mead on all six variables with a continuous penalty on every constraint.
    Penalty,
}

/// Flags of `trainsweep refine`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Writes DIR/report.txt (every table), DIR/optima.json (the --json array), DIR/refine.json \
(everything, with the comparisons), DIR/candidates.csv (every refined candidate), \
DIR/winner.png, DIR/winner.svg, DIR/winner_trajectory.csv and DIR/winner.toml (usable with \
`trainsweep simulate --design`). docs/refine.md describes the method and the files.

Exit codes: 0 a winner was found and every optimum passed its local check, 1 no feasible design \
at all or a failed local check (report and files still written), 2 bad input.")]
pub struct Args {
    /// The sweep's dataset directory (its --out), e.g. out/default from
    /// `trainsweep sweep sweeps/default.toml`.
    pub dataset: PathBuf,

    /// Candidates per material and placement: the fastest feasible samples, filled up with
    /// the least infeasible ones.
    #[arg(long, value_name = "K", default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub top: u32,

    /// How the optimiser treats the pressure.
    #[arg(long, value_enum, default_value = "reduced")]
    pub method: Method,

    /// Output directory (created).
    #[arg(long, value_name = "DIR", default_value = "out/refine")]
    pub out: PathBuf,

    /// Print the optima as a JSON array instead of the tables.
    #[arg(long)]
    pub json: bool,

    /// Print every material's item-5 table and margins (they are always in DIR/report.txt).
    #[arg(long)]
    pub all_tables: bool,

    /// Worker threads [default: every core].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,

    /// Designs evaluated by each optimum's local check.
    #[arg(long, value_name = "N", default_value_t = 100_000,
          value_parser = clap::value_parser!(u32).range(77..))]
    pub check_samples: u32,

    /// Designs of each optimum's reduced local check (each set to its best pressure).
    #[arg(long, value_name = "N", default_value_t = 4096,
          value_parser = clap::value_parser!(u32).range(77..))]
    pub reduced_check_samples: u32,

    /// Half-width of the local check's box, as a fraction of each variable's range.
    #[arg(long, value_name = "FRACTION", default_value_t = 0.01, value_parser = parse_fraction)]
    pub check_box: f64,

    /// Seed of the local check's sample (results are the same for the same seed).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub seed: u64,

    /// Active-set polish of the best result of each corner [default: on for reduced, off for
    /// penalty, which stays the plain method].
    #[arg(long, value_name = "ON|OFF", value_parser = parse_on_off)]
    pub polish: Option<bool>,

    /// Extra starts per material and placement from the other groups' optima [default: 3 for
    /// reduced, 0 for penalty].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(0..=100))]
    pub cross_seeds: Option<u32>,

    /// Skip the handout's recipe.
    #[arg(long)]
    pub no_handout: bool,

    /// Model file (TOML) [default: the model stored in the dataset].
    #[arg(long, value_name = "FILE.toml")]
    pub model: Option<PathBuf>,

    /// RK4 step, s [default: the sweep's; 1e-5 .. 0.1, at most 10^8 steps up to max_time_s].
    #[arg(long, value_name = "S", allow_negative_numbers = true, value_parser = super::parse_dt)]
    pub dt: Option<f64>,

    /// No progress lines on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

fn parse_fraction(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v > 0.0 && v <= 0.5 => Ok(v),
        Ok(v) => Err(format!(
            "{v} is outside 0 < FRACTION <= 0.5; pass e.g. 0.01 for ±1 % of each range"
        )),
        Err(_) => Err("not a number; pass e.g. 0.01 for ±1 % of each range".into()),
    }
}

fn parse_on_off(s: &str) -> Result<bool, String> {
    match s.trim().to_ascii_lowercase().as_str() {
        "on" | "true" | "yes" => Ok(true),
        "off" | "false" | "no" => Ok(false),
        _ => Err("pass on or off".into()),
    }
}

/// Runs `trainsweep refine`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let started = Instant::now();
    let progress = !args.quiet;
    let info = refine::candidates::dataset_model(&args.dataset)?;
    let params = match &args.model {
        Some(path) => super::given(Params::from_file(path), "--model")?,
        None => info.params.clone(),
    };
    let sim = SimOptions::with_dt(args.dt.unwrap_or(info.dt_s));
    let field = match (args.dt, &args.model) {
        (Some(_), None) => "--dt".to_string(),
        (Some(_), Some(m)) => format!("--dt (with --model {})", m.display()),
        (None, _) => format!("{}: the sweep's dt_s", info.file.display()),
    };
    sim.check(&params, &field)?;
    let method = match args.method {
        Method::Reduced => LibMethod::Reduced,
        Method::Penalty => LibMethod::Penalty,
    };
    let plain = method == LibMethod::Penalty;
    let opts = RefineOptions {
        method,
        polish: args.polish.unwrap_or(!plain),
        cross_seeds: args
            .cross_seeds
            .map_or(if plain { 0 } else { 3 }, |n| n as usize),
        sim,
        check: CheckOptions {
            samples: args.check_samples as usize,
            reduced_samples: args.reduced_check_samples as usize,
            half_width: args.check_box,
            seed: args.seed,
            ..CheckOptions::default()
        },
        handout: !args.no_handout,
        ..RefineOptions::default()
    };
    opts.validate()?;

    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.map_or(0, |n| n as usize))
        .build()
        .context("cannot start the worker threads")?;
    let set =
        pool.install(|| refine::read_candidates(&params, &args.dataset, args.top as usize))?;
    if progress {
        eprintln!(
            "refine: {} candidates for {} material/placement groups from {} ({:.1} s)",
            set.len(),
            set.groups.len(),
            args.dataset.display(),
            started.elapsed().as_secs_f64()
        );
    }
    let report = pool.install(|| refine::refine(&params, &set, &opts))?;
    if progress {
        eprintln!(
            "refine: {} kernel evaluations, {} in local checks ({:.1} s)",
            report.kernel_evals(),
            report.check_evals(),
            started.elapsed().as_secs_f64()
        );
    }

    write_outputs(&args.out, &report, &params, &opts)?;

    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&output::json_array(&report))?
        );
    } else {
        print!("{}", output::text_report(&report, &params, args.all_tables));
        println!(
            "\nwrote {} (all tables), optima.json, refine.json, candidates.csv, winner.png, \
             winner.svg, winner_trajectory.csv, winner.toml",
            args.out.join("report.txt").display()
        );
    }
    Ok(if report.winner.is_some() && report.checks_passed() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// Creates `dir` and writes every file into it, each atomically.
fn write_outputs(
    dir: &Path,
    report: &refine::RefineReport,
    params: &Params,
    opts: &RefineOptions,
) -> anyhow::Result<()> {
    super::create_out_dir(dir)?;
    let text = output::text_report(report, params, true);
    trainsweep::io::write_atomic(&dir.join("report.txt"), text.as_bytes())?;
    let mut optima = serde_json::to_string_pretty(&output::json_array(report))?;
    optima.push('\n');
    trainsweep::io::write_atomic(&dir.join("optima.json"), optima.as_bytes())?;
    let mut all = serde_json::to_string_pretty(&output::report_json(report))?;
    all.push('\n');
    trainsweep::io::write_atomic(&dir.join("refine.json"), all.as_bytes())?;
    trainsweep::io::write_atomic(
        &dir.join("candidates.csv"),
        output::candidates_csv(report).as_bytes(),
    )?;
    if let Some(w) = report.winner() {
        let (eval, traj) = record(params, &w.design, &opts.sim);
        let title = format!(
            "Refined optimum: {}, piston {}, t_finish {:.6} s",
            w.design.material,
            w.design.placement,
            eval.outcome.t_finish_s.unwrap_or(f64::NAN)
        );
        report::plot_trajectory(
            &traj,
            &eval,
            params,
            &title,
            &dir.join("winner.png"),
            &dir.join("winner.svg"),
        )?;
        trainsweep::io::write_atomic(&dir.join("winner_trajectory.csv"), traj.to_csv().as_bytes())?;
        let design = toml::to_string(&w.design).context("cannot write the design as TOML")?;
        trainsweep::io::write_atomic(&dir.join("winner.toml"), design.as_bytes())?;
    }
    Ok(())
}
