//! `trainsweep robust DATASET`: the fastest train of every material and placement that still
//! obeys every rule when the gauge reads up to E off and C_r, C_d and mu_s are off by their
//! relative errors; the trade-off of the winner's material and placement; Monte Carlo
//! validation of the robust winner and of the nominal optimum.
//!
//! Flags become a validated [`Uncertainty`] and [`RefineOptions`] first; then the dataset's top
//! candidates are read (only those: the same rows `refine` reads), refined nominally (the
//! nominal optima seed the robust search and are reported beside it), and the robust study
//! runs ([`trainsweep::robust::study`]). Every file is written to `--out` before anything is
//! printed. The model and the RK4 step are the sweep's own unless `--model` or `--dt` say
//! otherwise.
//!
//! Exit codes: 0 a robust winner was found, every robust optimum passed its local checks and
//! every Monte Carlo draw of the winner is a legal run; 1 the job ran but one of those failed
//! (report and files still written); 2 bad input.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context as _;
use serde_json::json;
use trainsweep::refine::{self, CheckOptions, Nominal, RefineOptions};
use trainsweep::robust::{self, output, RobustModel, Study, StudyOptions, Uncertainty, PSI_PA};
use trainsweep::{record, report, Params, SimOptions};

/// Flags of `trainsweep robust`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Writes DIR/report.txt (every table), DIR/robust.json (the --json array), DIR/study.json \
(everything: the array, the nominal optima, the trade-off, the Monte Carlo shares), \
DIR/tradeoff.csv, DIR/tradeoff.png, DIR/tradeoff.svg, DIR/winner.toml (the robust winner at its \
gauge setting, usable with `trainsweep simulate --design`) and DIR/winner.png/.svg (its slow \
corner). docs/robust.md describes the uncertainty model, the worst corners and the method.

Exit codes: 0 a robust winner was found, every robust optimum passed its local checks and every \
Monte Carlo draw of the winner is a legal run, 1 one of those failed (report and files still \
written), 2 bad input.")]
pub struct Args {
    /// The sweep's dataset directory (its --out), e.g. out/default from
    /// `trainsweep sweep sweeps/default.toml`.
    pub dataset: PathBuf,

    /// Gauge reading error E, psi: the true initial pressure is anywhere in
    /// [setting - E, setting + E], and that band must lie inside Table 2's pressure range.
    #[arg(
        long,
        value_name = "E",
        default_value_t = 1.0,
        allow_negative_numbers = true
    )]
    pub gauge_psi: f64,

    /// Relative error of the rolling resistance C_r (0.2 = ±20 %).
    #[arg(
        long,
        value_name = "F",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub cr_rel: f64,

    /// Relative error of the drag coefficient C_d.
    #[arg(
        long,
        value_name = "F",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub cd_rel: f64,

    /// Relative error of the static friction coefficient mu_s.
    #[arg(
        long,
        value_name = "F",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub mu_rel: f64,

    /// Candidates per material and placement read from the dataset: the fastest feasible
    /// samples, filled up with the least infeasible ones.
    #[arg(long, value_name = "K", default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub top: u32,

    /// Print the robust optima as a JSON array instead of the tables.
    #[arg(long)]
    pub json: bool,

    /// Output directory (created).
    #[arg(long, value_name = "DIR", default_value = "out/robust")]
    pub out: PathBuf,

    /// Monte Carlo draws per design (0 skips the validation).
    #[arg(long, value_name = "N", default_value_t = 100_000)]
    pub draws: u64,

    /// Seed of the Monte Carlo draws and of the local checks' samples.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub seed: u64,

    /// Skip the trade-off (gauge error 0..3 psi, C_r error 0..20 %).
    #[arg(long)]
    pub no_trade_off: bool,

    /// Parts catalogue (TOML or CSV) for the robust realistic train [default: the built-in
    /// one].
    #[arg(long, value_name = "FILE")]
    pub catalogue: Option<PathBuf>,

    /// Skip the parts search with the robust objective.
    #[arg(long)]
    pub no_parts: bool,

    /// Designs evaluated by each robust optimum's local check (each at its corners).
    #[arg(long, value_name = "N", default_value_t = 100_000,
          value_parser = clap::value_parser!(u32).range(77..))]
    pub check_samples: u32,

    /// Worker threads [default: every core]; the results are the same for any N.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,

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

impl Args {
    /// The uncertainty box of the flags (not yet validated).
    fn uncertainty(&self) -> Uncertainty {
        Uncertainty {
            gauge_error_pa: self.gauge_psi * PSI_PA,
            rolling_resistance_rel: self.cr_rel,
            drag_rel: self.cd_rel,
            friction_rel: self.mu_rel,
        }
    }
}

/// Runs `trainsweep robust`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let started = Instant::now();
    let progress = !args.quiet;
    let info = refine::candidates::dataset_model(&args.dataset)?;
    let params = match &args.model {
        Some(path) => super::given(Params::from_file(path), "--model")?,
        None => info.params.clone(),
    };
    let unc = args.uncertainty();
    unc.validate(&params)?;
    let catalogue = match &args.catalogue {
        Some(path) => super::given(trainsweep::parts::Catalogue::from_file(path), "--catalogue")?,
        None => trainsweep::parts::Catalogue::embedded(),
    };
    let sim = SimOptions::with_dt(args.dt.unwrap_or(info.dt_s));
    let field = match (args.dt, &args.model) {
        (Some(_), None) => "--dt".to_string(),
        (Some(_), Some(m)) => format!("--dt (with --model {})", m.display()),
        (None, _) => format!("{}: the sweep's dt_s", info.file.display()),
    };
    sim.check(&params, &field)?;
    let opts = RefineOptions {
        check: CheckOptions {
            samples: args.check_samples as usize,
            seed: args.seed,
            ..CheckOptions::default()
        },
        ..robust::default_options(sim)
    };
    opts.validate()?;
    let so = StudyOptions {
        trade_off: !args.no_trade_off,
        draws: usize::try_from(args.draws).context("--draws is too large for this machine")?,
        seed: args.seed,
    };

    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.map_or(0, |n| n as usize))
        .build()
        .context("cannot start the worker threads")?;
    let set =
        pool.install(|| refine::read_candidates(&params, &args.dataset, args.top as usize))?;
    let say = |msg: String| {
        if progress {
            eprintln!("robust [{:>6.1} s] {msg}", started.elapsed().as_secs_f64());
        }
    };
    say(format!(
        "{} candidates for {} material/placement groups from {}",
        set.len(),
        set.groups.len(),
        args.dataset.display()
    ));
    let nominal = pool.install(|| refine::refine_with(&Nominal(&params), &set, &opts))?;
    say(format!(
        "nominal optima refined (winner {})",
        nominal
            .winner()
            .and_then(|e| e.outcome.t_finish_s)
            .map_or("none".into(), |t| format!("{t:.6} s"))
    ));
    let st = pool.install(|| robust::study(&params, &set, unc, &opts, &nominal, &so))?;
    say(format!(
        "robust optima ({}): {} kernel runs, {} in local checks; winner {}",
        unc.describe(),
        st.robust.kernel_evals,
        st.robust.check_evals,
        st.robust
            .winner()
            .and_then(|g| g.worst_t_finish_s())
            .map_or("none".into(), |t| format!("{t:.6} s worst case"))
    ));

    let searches = if args.no_parts {
        Vec::new()
    } else {
        robust_parts(&params, &catalogue, unc, sim, &pool)?
    };
    let train = fastest(&searches);
    say(format!(
        "robust realistic train: {}",
        train.map_or("none".into(), |t| format!(
            "{} piston {} at {:.6} s worst case",
            t.material,
            t.placement,
            t.objective_t_finish_s()
        ))
    ));

    write_outputs(
        &args.out,
        &st,
        &nominal,
        &params,
        &sim,
        (train, args.no_parts),
    )?;

    if args.json {
        super::print_stdout(&format!(
            "{}\n",
            serde_json::to_string_pretty(&output::json_array(&st.robust))?
        ))?;
    } else {
        super::print_stdout(&text_report(&st, &params))?;
        super::print_stdout(&parts_text(train, args.no_parts))?;
        super::print_stdout(&format!(
            "\nwrote {} (all tables), robust.json, study.json, tradeoff.csv, tradeoff.png, \
             tradeoff.svg, winner.toml, winner.png, winner.svg\n",
            args.out.join("report.txt").display()
        ))?;
    }
    let mc_ok = st.mc_robust.as_ref().is_none_or(|m| m.legal == m.draws);
    Ok(
        if st.robust.winner.is_some() && st.robust.checks_passed() && mc_ok {
            ExitCode::SUCCESS
        } else {
            ExitCode::from(1)
        },
    )
}

/// Every table of the study as text.
pub(crate) fn text_report(st: &Study, params: &Params) -> String {
    let mut s = String::new();
    let unc = &st.robust.uncertainty;
    s.push_str(&format!(
        "Robust optima ({}); worst case = slowest corner of the box, * = winner\n\n",
        unc.describe()
    ));
    s.push_str(&output::summary_table(&st.robust).render());
    if let Some(w) = st.robust.winner() {
        if let (Some(o), Ok(model)) = (w.optimum, RobustModel::new(params, *unc)) {
            s.push_str(&format!(
                "\nWinner: {} piston {}: set the gauge to {} (band {:.2} .. {:.2} kPa); worst \
                 case {:.6} s, nominal {:.6} s. Its corners:\n\n",
                w.material,
                w.placement,
                output::kpa_psi(o.setting_pa()),
                o.band.lo / 1e3,
                o.band.hi / 1e3,
                o.worst_t_finish_s().unwrap_or(f64::NAN),
                o.nominal_t_finish_s().unwrap_or(f64::NAN),
            ));
            s.push_str(&output::corner_table(&o, &model).render());
        }
    }
    if let Some(tr) = &st.trade_off {
        s.push_str(&format!(
            "\nTrade-off ({} piston {}; the other errors as above)\n\n",
            tr.material, tr.placement
        ));
        s.push_str(&output::tradeoff_table(tr).render());
    }
    let mut rows = Vec::new();
    if let Some(m) = &st.mc_robust {
        rows.push(("robust winner", m));
    }
    if let Some(m) = &st.mc_nominal {
        rows.push(("nominal optimum", m));
    }
    if !rows.is_empty() {
        s.push_str(&format!(
            "\nMonte Carlo: uniform draws in the box ({}), seed {}\n\n",
            unc.describe(),
            rows[0].1.seed
        ));
        s.push_str(&output::montecarlo_table(&rows).render());
    }
    s
}

/// The robust realistic train as text: parts, cut length, gauge setting, band, times.
fn parts_text(train: Option<&trainsweep::parts::RealisticTrain>, skipped: bool) -> String {
    match train {
        Some(t) => {
            let band = t.uncertainty.map(|u| u.band(t.p0_gauge_pa));
            format!(
                "\nRobust realistic train: {} piston {}, tube cut to {:.1} mm; set the gauge to \
                 {:.1} kPa ({:.2} psi){}; worst case {:.6} s, nominal {:.6} s\n\n{}",
                t.material,
                t.placement,
                t.tank_length_m * 1e3,
                t.p0_gauge_pa / 1e3,
                t.p0_gauge_pa / PSI_PA,
                band.map_or(String::new(), |b| format!(
                    " (true pressure {:.1} .. {:.1} kPa)",
                    b.lo / 1e3,
                    b.hi / 1e3
                )),
                t.objective_t_finish_s(),
                t.t_finish_s(),
                trainsweep::parts::PartsList::from_train(t).to_markdown()
            )
        }
        None if skipped => String::new(),
        None => "\nNo catalogue train is robust for this box.\n".into(),
    }
}

/// The study as one JSON document.
pub(crate) fn study_json(st: &Study, nominal: &refine::RefineReport) -> serde_json::Value {
    json!({
        "uncertainty": st.robust.uncertainty.to_json(),
        "robust": output::json_array(&st.robust),
        "nominal": refine::output::json_array(nominal),
        "trade_off": st.trade_off.as_ref().map(output::tradeoff_json),
        "monte_carlo": {
            "robust_winner": st.mc_robust,
            "nominal_optimum": st.mc_nominal,
        },
        "kernel_evals": st.robust.kernel_evals,
        "check_evals": st.robust.check_evals,
    })
}

/// Creates `dir` and writes every file into it, each atomically.
fn write_outputs(
    dir: &Path,
    st: &Study,
    nominal: &refine::RefineReport,
    params: &Params,
    sim: &SimOptions,
    (train, no_parts): (Option<&trainsweep::parts::RealisticTrain>, bool),
) -> anyhow::Result<()> {
    super::create_out_dir(dir)?;
    let text = text_report(st, params) + &parts_text(train, no_parts);
    trainsweep::io::write_atomic(&dir.join("report.txt"), text.as_bytes())?;
    let mut a = serde_json::to_string_pretty(&output::json_array(&st.robust))?;
    a.push('\n');
    trainsweep::io::write_atomic(&dir.join("robust.json"), a.as_bytes())?;
    let mut doc = study_json(st, nominal);
    doc["robust_realistic"] = train.map_or(serde_json::Value::Null, |t| t.to_json());
    let mut all = serde_json::to_string_pretty(&doc)?;
    all.push('\n');
    trainsweep::io::write_atomic(&dir.join("study.json"), all.as_bytes())?;
    write_tradeoff(dir, st)?;
    if let Some(o) = st.robust.winner().and_then(|w| w.optimum) {
        let design = toml::to_string(&o.eval.design).context("cannot write the design as TOML")?;
        trainsweep::io::write_atomic(&dir.join("winner.toml"), design.as_bytes())?;
        let model = RobustModel::new(params, st.robust.uncertainty)?;
        let slow = &o.corners.slow.design;
        let (eval, traj) = record(model.corner_params(robust::Corner::Slow), slow, sim);
        let title = format!(
            "Robust winner, slow corner: {}, piston {}, P0 {:.2} kPa, t_finish {:.6} s",
            slow.material,
            slow.placement,
            slow.p0_gauge_pa / 1e3,
            eval.outcome.t_finish_s.unwrap_or(f64::NAN)
        );
        report::plot_trajectory(
            &traj,
            &eval,
            model.corner_params(robust::Corner::Slow),
            &title,
            &dir.join("winner.png"),
            &dir.join("winner.svg"),
        )?;
    }
    Ok(())
}

/// The trade-off's CSV and plot, when there is one.
pub(crate) fn write_tradeoff(dir: &Path, st: &Study) -> anyhow::Result<()> {
    let Some(tr) = &st.trade_off else {
        return Ok(());
    };
    trainsweep::io::write_atomic(
        &dir.join("tradeoff.csv"),
        output::tradeoff_csv(tr).as_bytes(),
    )?;
    let nominal_t = st
        .robust
        .group(tr.material, tr.placement)
        .and_then(|g| g.nominal_optimum)
        .and_then(|e| e.outcome.t_finish_s);
    let title = format!(
        "Price of robustness: {}, piston {} ({})",
        tr.material,
        tr.placement,
        tr.base.describe()
    );
    report::plot_tradeoff(
        tr,
        nominal_t,
        &title,
        &dir.join("tradeoff.png"),
        &dir.join("tradeoff.svg"),
    )?;
    Ok(())
}

/// The robust realistic train of every material and placement: the parts search with the
/// robust objective for `unc`.
pub(crate) fn robust_parts(
    params: &Params,
    catalogue: &trainsweep::parts::Catalogue,
    unc: Uncertainty,
    sim: SimOptions,
    pool: &rayon::ThreadPool,
) -> anyhow::Result<Vec<trainsweep::parts::SearchReport>> {
    let sopts = trainsweep::parts::SearchOptions {
        sim,
        uncertainty: Some(unc),
        ..trainsweep::parts::SearchOptions::default()
    };
    let mut out = Vec::new();
    for m in trainsweep::Material::ALL {
        for pl in trainsweep::Placement::ALL {
            let r = pool
                .install(|| trainsweep::parts::search(params, catalogue, m, pl, None, &sopts))
                .with_context(|| format!("robust search of the catalogue for {m}, piston {pl}"))?;
            out.push(r);
        }
    }
    Ok(out)
}

/// The fastest robust realistic train (worst case) of the searches.
pub(crate) fn fastest(
    reports: &[trainsweep::parts::SearchReport],
) -> Option<&trainsweep::parts::RealisticTrain> {
    reports
        .iter()
        .filter_map(|r| r.best.as_ref())
        .min_by(|a, b| {
            a.objective_t_finish_s()
                .total_cmp(&b.objective_t_finish_s())
        })
}
