//! Simulate one design: the stage's config (the design from a preset, a file or the eight
//! values, overrides on top), its evaluation, trajectory and JSON object, and the files
//! `trainsweep simulate` writes (`trajectory.csv`, `trajectory.png`, `trajectory.svg`,
//! `result.json`, `design.toml`).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::inputs::{parse_material, parse_placement, read, ModelFile, Step};
use crate::error::{Error, Result};
use crate::model::{Bounds, Design, Material, Params, Placement, Var};
use crate::sim::{record, CoastMethod, Evaluation, SimOptions, Trajectory};
use crate::{io, report, view};

/// A built-in design.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// The handout's Table 4 initial guess: stainless steel, piston behind.
    Table4,
}

/// Everything `trainsweep simulate` is told: the design comes from `preset`, from the
/// `design` file, or from all eight values; values given alongside a preset or file override
/// it. The command line flattens it into its flags (`--tank-length`, `--pressure`, ...);
/// serde and code use the dataset's column names (`tank_length_m`, `p0_gauge_pa`, ...).
#[derive(Debug, Clone, Default, PartialEq, clap::Args, Serialize, Deserialize)]
#[serde(default)]
pub struct SimulateConfig {
    /// Tank (train) length L_t, m [Table 2: 0.2 .. 0.3].
    #[arg(long = "tank-length", value_name = "M", allow_negative_numbers = true, value_parser = positive(Var::TankLength))]
    pub tank_length_m: Option<f64>,
    /// Tank outer radius r_o, m [0.05 .. 0.2].
    #[arg(long = "tank-radius", value_name = "M", allow_negative_numbers = true, value_parser = positive(Var::TankRadius))]
    pub tank_radius_m: Option<f64>,
    /// Initial tank gauge pressure P0_gauge, Pa [70000 .. 200000].
    #[arg(long = "pressure", value_name = "PA", allow_negative_numbers = true, value_parser = positive(Var::P0Gauge))]
    pub p0_gauge_pa: Option<f64>,
    /// Pinion gear radius r_g, m [0.002 .. 0.01].
    #[arg(long = "gear-radius", value_name = "M", allow_negative_numbers = true, value_parser = positive(Var::GearRadius))]
    pub gear_radius_m: Option<f64>,
    /// Piston stroke (= rack length) L_r, m [0.1 .. 0.5].
    #[arg(long = "stroke", value_name = "M", allow_negative_numbers = true, value_parser = positive(Var::Stroke))]
    pub stroke_m: Option<f64>,
    /// Piston radius r_p, m [0.02 .. 0.04].
    #[arg(long = "piston-radius", value_name = "M", allow_negative_numbers = true, value_parser = positive(Var::PistonRadius))]
    pub piston_radius_m: Option<f64>,
    /// Tube material: pvc, acrylic, galvanized_steel, stainless_steel, titanium, copper,
    /// aluminum_6061 (case and aliases such as "stainless" or "aluminium" accepted).
    #[arg(long, value_name = "NAME", value_parser = parse_material)]
    pub material: Option<Material>,
    /// Piston placement: behind (a caboose) or underneath.
    #[arg(long, value_name = "WHERE", value_parser = parse_placement)]
    pub placement: Option<Placement>,
    /// Design file (TOML): tank_length_m, tank_radius_m, p0_gauge_pa, gear_radius_m,
    /// stroke_m, piston_radius_m, material, placement.
    #[arg(long, value_name = "FILE.toml", conflicts_with = "preset")]
    pub design: Option<PathBuf>,
    /// A built-in design.
    #[arg(long, value_enum, value_name = "NAME")]
    pub preset: Option<Preset>,
    /// The RK4 step (`--dt`).
    #[command(flatten)]
    #[serde(flatten)]
    pub step: Step,
    /// The model file (`--model`).
    #[command(flatten)]
    #[serde(flatten)]
    pub model: ModelFile,
    /// Coast-stage integration.
    #[arg(long, value_enum, default_value = "closed-form")]
    pub coast: CoastMethod,
    /// Simulate a design outside its Table 2 bounds anyway (the report flags `bounds`).
    #[arg(long)]
    pub allow_out_of_bounds: bool,
}

/// A value parser for a design flag: a finite number greater than 0 (the range itself is
/// checked against the model's bounds later; the message gives Table 2's).
fn positive(var: Var) -> impl Fn(&str) -> std::result::Result<f64, String> + Clone {
    move |s: &str| {
        let r = Bounds::default().get(var);
        let fix = format!(
            "Table 2 allows {} ..= {} {}: pass a value in that range, e.g. {}",
            r.lo,
            r.hi,
            var.unit(),
            Design::TABLE4.get(var)
        );
        match s.trim().parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
            Ok(v) if v.is_finite() => Err(format!("{v} is not greater than 0; {fix}")),
            Ok(_) => Err(format!("not a finite number; {fix}")),
            Err(_) => Err(format!("not a number; {fix}")),
        }
    }
}

const ALL_FLAGS: &str = "--tank-length, --tank-radius, --pressure, --gear-radius, --stroke, \
                         --piston-radius, --material and --placement";

impl SimulateConfig {
    /// The config of one given design (built-in model, default step).
    pub fn of(d: &Design) -> Self {
        let v = |var| Some(d.get(var));
        SimulateConfig {
            tank_length_m: v(Var::TankLength),
            tank_radius_m: v(Var::TankRadius),
            p0_gauge_pa: v(Var::P0Gauge),
            gear_radius_m: v(Var::GearRadius),
            stroke_m: v(Var::Stroke),
            piston_radius_m: v(Var::PistonRadius),
            material: Some(d.material),
            placement: Some(d.placement),
            ..SimulateConfig::default()
        }
    }

    /// The value given for `var`, if any (the order of [`Var::ALL`], as a design's array).
    fn value(&self, var: Var) -> Option<f64> {
        [
            self.tank_length_m,
            self.tank_radius_m,
            self.p0_gauge_pa,
            self.gear_radius_m,
            self.stroke_m,
            self.piston_radius_m,
        ][var as usize]
    }

    fn any_value(&self) -> bool {
        Var::ALL.into_iter().any(|v| self.value(v).is_some())
            || self.material.is_some()
            || self.placement.is_some()
    }

    /// The validated run: reads the files, checks the design and the step, writes nothing.
    fn resolve(&self) -> Result<Simulation> {
        let params = self.model.load_or_default()?;
        let (base, source) = self.base()?;
        let design = match base {
            Some(mut d) => {
                self.override_values(&mut d);
                d
            }
            None => self.design_from_values()?,
        };
        design.check_values("")?;
        if !self.allow_out_of_bounds {
            self.check_bounds(&design, &params)?;
        }
        let sim = SimOptions {
            dt_s: self.step.or_default(),
            coast: self.coast,
        };
        let field = match &self.model.model {
            Some(path) => format!("--dt (with --model {})", path.display()),
            None => "--dt".to_string(),
        };
        sim.check(&params, &field)?;
        let overrides = if self.any_value() && base.is_some() {
            " (with overrides)"
        } else {
            ""
        };
        let title = format!(
            "{source}: {}, piston {}{overrides}",
            design.material.name(),
            design.placement.name()
        );
        Ok(Simulation {
            params,
            design,
            sim,
            title,
        })
    }

    /// The design the values start from (a preset or a file) and its name for the title.
    fn base(&self) -> Result<(Option<Design>, String)> {
        if let Some(Preset::Table4) = self.preset {
            return Ok((Some(Design::TABLE4), "Table 4 guess".to_string()));
        }
        let Some(path) = &self.design else {
            return Ok((None, "Design".to_string()));
        };
        let text = read(path, "--design")?;
        let d = Design::from_toml(path, &text).map_err(|e| e.quoting_line(&text))?;
        let name = path.file_name().map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        Ok((Some(d), name))
    }

    /// The values given alongside a preset or file override its own.
    fn override_values(&self, d: &mut Design) {
        for var in Var::ALL {
            if let Some(v) = self.value(var) {
                d.set(var, v);
            }
        }
        d.material = self.material.unwrap_or(d.material);
        d.placement = self.placement.unwrap_or(d.placement);
    }

    /// Table 2's bounds (or the model's), naming where the value outside came from.
    fn check_bounds(&self, design: &Design, params: &Params) -> Result<()> {
        let Err(err) = design.check_bounds(&params.bounds) else {
            return Ok(());
        };
        let var = match &err {
            Error::OutOfBounds { name, .. } => Var::from_name(name),
            _ => None,
        };
        let from = match (var, &self.design) {
            (Some(v), _) if self.value(v).is_some() => v.flag().to_string(),
            _ if self.preset.is_some() => "--preset table4".into(),
            (_, Some(path)) => path.display().to_string(),
            (_, None) => "design flags".into(),
        };
        Err(err.context(from))
    }

    /// The design from the eight values alone; every one must be given.
    fn design_from_values(&self) -> Result<Design> {
        if !self.any_value() {
            return Err(Error::Input(format!(
                "no design given; pass --preset table4, --design FILE.toml, or all of {ALL_FLAGS}"
            )));
        }
        let mut missing: Vec<&str> = Var::ALL
            .into_iter()
            .filter(|v| self.value(*v).is_none())
            .map(Var::flag)
            .collect();
        missing.extend(self.material.is_none().then_some("--material"));
        missing.extend(self.placement.is_none().then_some("--placement"));
        match (self.material, self.placement, missing.is_empty()) {
            (Some(material), Some(placement), true) => {
                let x = Var::ALL.map(|v| self.value(v).unwrap_or(f64::NAN));
                Ok(Design::from_array(x, material, placement))
            }
            _ => Err(Error::Input(format!(
                "incomplete design: missing {}; a design from flags needs all of {ALL_FLAGS} \
                 (or start from --design FILE.toml or --preset table4 and override single values)",
                missing.join(", ")
            ))),
        }
    }
}

/// A design to simulate, read and checked.
#[derive(Debug, Clone)]
struct Simulation {
    params: Params,
    design: Design,
    sim: SimOptions,
    /// The plot's title.
    title: String,
}

/// The simulated design.
#[derive(Debug, Clone)]
pub struct Simulated {
    /// The design's run and every constraint's margin.
    pub evaluation: Evaluation,
    /// The run's points for the plot.
    pub trajectory: Trajectory,
    /// `view::evaluation_json` of the evaluation: the `--json` object.
    pub json: serde_json::Value,
    run: Simulation,
}

/// Reads and checks the config's design, then simulates it and records its trajectory.
///
/// ```
/// use trainsweep::pipeline::{simulate, Preset, SimulateConfig};
/// let config = SimulateConfig { preset: Some(Preset::Table4), ..SimulateConfig::default() };
/// let sim = simulate(&config).unwrap();
/// assert!(!sim.evaluation.feasible()); // Table 4's guess breaks three rules
/// assert_eq!(sim.json["violations"], serde_json::json!(["height", "width", "wheel_slip"]));
/// ```
pub fn simulate(config: &SimulateConfig) -> Result<Simulated> {
    let run = config.resolve()?;
    let (evaluation, trajectory) = record(&run.params, &run.design, &run.sim);
    let json = view::evaluation_json(&evaluation, &run.sim);
    Ok(Simulated {
        evaluation,
        trajectory,
        json,
        run,
    })
}

/// The files [`Simulated::write`] writes, in order.
pub const FILES: [&str; 5] = [
    "trajectory.csv",
    "trajectory.png",
    "trajectory.svg",
    "result.json",
    "design.toml",
];

impl Simulated {
    /// The human report: results table, race, constraints, notes and the verdict.
    pub fn text(&self) -> String {
        view::full_report(&self.evaluation, &self.run.params, &self.run.title)
    }

    /// Creates `dir` and writes `FILES` into it, each atomically; returns their paths.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>> {
        io::create_dir(dir)?;
        let path = |f: &str| dir.join(f);
        io::write_atomic(&path(FILES[0]), self.trajectory.to_csv().as_bytes())?;
        report::plot_trajectory(
            &self.trajectory,
            &self.evaluation,
            &self.run.params,
            &self.run.title,
            &path(FILES[1]),
            &path(FILES[2]),
        )?;
        io::write_json(&path(FILES[3]), &self.json)?;
        write_design(&path(FILES[4]), &self.run.design)?;
        Ok(FILES.map(path).to_vec())
    }
}

/// A design as a `--design` file.
pub(crate) fn write_design(path: &Path, design: &Design) -> Result<()> {
    let text = toml::to_string(design)
        .map_err(|e| Error::Internal(format!("cannot write the design as TOML: {e}")))?;
    io::write_atomic(path, text.as_bytes())
}
