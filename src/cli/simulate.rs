//! `trainsweep simulate`: one design in, its race out.
//!
//! Flags become a validated [`Design`], [`Params`] and [`SimOptions`] first; only then does
//! anything run or get written. The design comes from `--preset table4`, from `--design
//! FILE.toml`, or from the eight design flags; flags given alongside a preset or file override
//! its values. The report (stdout, or one JSON object with `--json`) and the files in `--out`
//! (trajectory.csv, trajectory.png, trajectory.svg, result.json, design.toml) come from
//! [`trainsweep::pipeline::simulate`].
//!
//! Exit codes: 0 feasible, 1 infeasible (report and files still written), 2 bad input.

use std::path::PathBuf;
use std::process::ExitCode;

use trainsweep::pipeline::{self, SimulateJob};
use trainsweep::{Bounds, CoastMethod, Design, Error, Material, Placement, SimOptions, Var};

use super::flags::{self, parse_material, parse_placement, quote_line, ModelFile, Out, Step};

/// A built-in design.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Preset {
    /// The handout's Table 4 initial guess: stainless steel, piston behind.
    Table4,
}

/// Coast integration, as spelled on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Coast {
    /// The exact closed form.
    ClosedForm,
    /// RK4 with the thrust stage's step (a cross-check).
    Rk4,
}

/// Flags of `trainsweep simulate`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
The design comes from --preset, --design or all eight design flags; design flags given with \
--preset or --design override its values.

Writes DIR/trajectory.csv, DIR/trajectory.png, DIR/trajectory.svg, DIR/result.json (the --json \
object) and DIR/design.toml (usable with --design).

Exit codes: 0 feasible design, 1 infeasible design (report and files still written), 2 bad input.")]
pub struct Args {
    /// Tank (train) length L_t, m [Table 2: 0.2 .. 0.3].
    #[arg(long, value_name = "M", allow_negative_numbers = true, value_parser = positive(Var::TankLength))]
    tank_length: Option<f64>,
    /// Tank outer radius r_o, m [0.05 .. 0.2].
    #[arg(long, value_name = "M", allow_negative_numbers = true, value_parser = positive(Var::TankRadius))]
    tank_radius: Option<f64>,
    /// Initial tank gauge pressure P0_gauge, Pa [70000 .. 200000].
    #[arg(long, value_name = "PA", allow_negative_numbers = true, value_parser = positive(Var::P0Gauge))]
    pressure: Option<f64>,
    /// Pinion gear radius r_g, m [0.002 .. 0.01].
    #[arg(long, value_name = "M", allow_negative_numbers = true, value_parser = positive(Var::GearRadius))]
    gear_radius: Option<f64>,
    /// Piston stroke (= rack length) L_r, m [0.1 .. 0.5].
    #[arg(long, value_name = "M", allow_negative_numbers = true, value_parser = positive(Var::Stroke))]
    stroke: Option<f64>,
    /// Piston radius r_p, m [0.02 .. 0.04].
    #[arg(long, value_name = "M", allow_negative_numbers = true, value_parser = positive(Var::PistonRadius))]
    piston_radius: Option<f64>,
    /// Tube material: pvc, acrylic, galvanized_steel, stainless_steel, titanium, copper,
    /// aluminum_6061 (case and aliases such as "stainless" or "aluminium" accepted).
    #[arg(long, value_name = "NAME", value_parser = parse_material)]
    material: Option<Material>,
    /// Piston placement: behind (a caboose) or underneath.
    #[arg(long, value_name = "WHERE", value_parser = parse_placement)]
    placement: Option<Placement>,
    /// Design file (TOML): tank_length_m, tank_radius_m, p0_gauge_pa, gear_radius_m,
    /// stroke_m, piston_radius_m, material, placement.
    #[arg(long, value_name = "FILE.toml", conflicts_with = "preset")]
    design: Option<PathBuf>,
    /// A built-in design.
    #[arg(long, value_enum, value_name = "NAME")]
    preset: Option<Preset>,
    #[command(flatten)]
    step: Step,
    #[command(flatten)]
    model: ModelFile,
    /// Coast-stage integration.
    #[arg(long, value_enum, default_value = "closed-form")]
    coast: Coast,
    /// Simulate a design outside its Table 2 bounds anyway (the report flags `bounds`).
    #[arg(long)]
    allow_out_of_bounds: bool,
    #[command(flatten)]
    out: Out,
    /// Print one JSON object on stdout instead of the human report.
    #[arg(long)]
    json: bool,
}

/// A value parser for a design flag: a finite number greater than 0 (the range itself is
/// checked against the model's bounds later; the message gives Table 2's).
fn positive(var: Var) -> impl Fn(&str) -> Result<f64, String> + Clone {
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

/// Where each design variable's value came from, for error messages.
#[derive(Debug, Clone)]
enum Origin {
    Preset,
    File(PathBuf),
    Flag,
}

impl Args {
    fn flag_value(&self, var: Var) -> Option<f64> {
        match var {
            Var::TankLength => self.tank_length,
            Var::TankRadius => self.tank_radius,
            Var::P0Gauge => self.pressure,
            Var::GearRadius => self.gear_radius,
            Var::Stroke => self.stroke,
            Var::PistonRadius => self.piston_radius,
        }
    }

    fn any_design_flag(&self) -> bool {
        Var::ALL.into_iter().any(|v| self.flag_value(v).is_some())
            || self.material.is_some()
            || self.placement.is_some()
    }

    /// Flags -> the validated job. Reads files, writes nothing.
    fn validate(&self) -> anyhow::Result<SimulateJob> {
        let params = self.model.load_or_default()?;
        let (base, origin, source) = self.base()?;
        let design = match base {
            Some(mut d) => {
                self.override_values(&mut d);
                d
            }
            None => self.design_from_flags()?,
        };
        design.check_values("")?;
        if !self.allow_out_of_bounds {
            self.check_bounds(&design, &params, &origin)?;
        }
        let sim = SimOptions {
            dt_s: self.step.or_default(),
            coast: match self.coast {
                Coast::ClosedForm => CoastMethod::ClosedForm,
                Coast::Rk4 => CoastMethod::Rk4,
            },
        };
        let field = match &self.model.model {
            Some(path) => format!("--dt (with --model {})", path.display()),
            None => "--dt".to_string(),
        };
        sim.check(&params, &field)?;
        let mut title = format!(
            "{}: {}, piston {}",
            source,
            design.material.name(),
            design.placement.name()
        );
        if self.any_design_flag() && base.is_some() {
            title.push_str(" (with overrides)");
        }
        Ok(SimulateJob {
            params,
            design,
            sim,
            title,
        })
    }

    /// The design the flags start from (a preset or a file), where it came from, and its
    /// name for the title.
    fn base(&self) -> anyhow::Result<(Option<Design>, Origin, String)> {
        if let Some(Preset::Table4) = self.preset {
            return Ok((
                Some(Design::TABLE4),
                Origin::Preset,
                "Table 4 guess".to_string(),
            ));
        }
        let Some(path) = &self.design else {
            return Ok((None, Origin::Flag, "Design".to_string()));
        };
        let text = flags::read(path, "--design")?;
        let d = Design::from_toml(path, &text).map_err(|e| quote_line(e, &text))?;
        let name = path.file_name().map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        Ok((Some(d), Origin::File(path.clone()), name))
    }

    /// The design flags given alongside a preset or file override its values.
    fn override_values(&self, d: &mut Design) {
        for var in Var::ALL {
            if let Some(v) = self.flag_value(var) {
                d.set(var, v);
            }
        }
        if let Some(m) = self.material {
            d.material = m;
        }
        if let Some(p) = self.placement {
            d.placement = p;
        }
    }

    /// Table 2's bounds (or the model's), with where the value outside came from.
    fn check_bounds(
        &self,
        design: &Design,
        params: &trainsweep::Params,
        origin: &Origin,
    ) -> anyhow::Result<()> {
        let Err(err) = design.check_bounds(&params.bounds) else {
            return Ok(());
        };
        let var = match &err {
            Error::OutOfBounds { name, .. } => Var::from_name(name),
            _ => None,
        };
        let from = match var {
            Some(v) if self.flag_value(v).is_some() => v.flag().to_string(),
            _ => match origin {
                Origin::Preset => "--preset table4".into(),
                Origin::File(p) => p.display().to_string(),
                Origin::Flag => "design flags".into(),
            },
        };
        Err(anyhow::Error::new(err).context(from))
    }

    /// The design from the eight flags alone; every one must be given.
    fn design_from_flags(&self) -> anyhow::Result<Design> {
        let all_flags = "--tank-length, --tank-radius, --pressure, --gear-radius, --stroke, \
                         --piston-radius, --material and --placement";
        if !self.any_design_flag() {
            anyhow::bail!(
                "no design given; pass --preset table4, --design FILE.toml, or all of {all_flags}"
            );
        }
        let mut missing: Vec<&str> = Var::ALL
            .into_iter()
            .filter(|v| self.flag_value(*v).is_none())
            .map(Var::flag)
            .collect();
        if self.material.is_none() {
            missing.push("--material");
        }
        if self.placement.is_none() {
            missing.push("--placement");
        }
        match (self.material, self.placement, missing.is_empty()) {
            (Some(material), Some(placement), true) => {
                let x = Var::ALL.map(|v| self.flag_value(v).unwrap_or(f64::NAN));
                Ok(Design::from_array(x, material, placement))
            }
            _ => anyhow::bail!(
                "incomplete design: missing {}; a design from flags needs all of {all_flags} \
                 (or start from --design FILE.toml or --preset table4 and override single values)",
                missing.join(", ")
            ),
        }
    }
}

/// Runs `trainsweep simulate`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let job = args.validate()?;
    let sim = pipeline::simulate(&job);
    let files = sim.write(&args.out.dir("simulate"), &job)?;
    let text = if args.json {
        format!("{}\n", serde_json::to_string_pretty(&sim.json)?)
    } else {
        let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
        format!("{}\nwrote {}\n", sim.text(&job), names.join(", "))
    };
    super::print_stdout(&text)?;
    Ok(super::answer(sim.evaluation.feasible()))
}
