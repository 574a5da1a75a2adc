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

use std::path::PathBuf;
use std::process::ExitCode;

use trainsweep::parts::{Catalogue, SearchOptions};
use trainsweep::pipeline::{self, PartsJob};
use trainsweep::{Design, Material, Placement, SimOptions};

use super::flags::{
    self, parse_material, parse_placement, quote_line, ModelFile, Out, Quiet, Step,
};

/// Flags of `trainsweep parts`.
#[derive(Debug, clap::Args)]
#[command(after_help = "\
Writes DIR/parts.md (summary, parts lists, robustness) and DIR/parts.json (the --json object).

Exit codes: 0 every material searched has a feasible realistic train, 1 some have none, \
2 bad input.")]
pub struct Args {
    /// Tube material(s), comma-separated: pvc, acrylic, galvanized_steel, stainless_steel,
    /// titanium, copper, aluminum_6061 [default: all seven].
    #[arg(long, value_name = "NAME", value_delimiter = ',', value_parser = parse_material)]
    material: Vec<Material>,
    /// Piston placement: behind or underneath [default: both, the faster one reported].
    #[arg(long, value_name = "WHERE", value_parser = parse_placement)]
    placement: Option<Placement>,
    /// Parts catalogue (TOML, or CSV when the name ends in .csv) [default: the embedded
    /// data/catalogue.toml]; docs/parts.md describes the format.
    #[arg(long, value_name = "FILE")]
    catalogue: Option<PathBuf>,
    #[command(flatten)]
    model: ModelFile,
    /// Ideal optimum design file(s) (TOML, as for `simulate --design`): the report gives the
    /// realistic train's gap to the one of the same material and placement.
    #[arg(long, value_name = "FILE.toml")]
    ideal: Vec<PathBuf>,
    #[command(flatten)]
    step: Step,
    #[command(flatten)]
    out: Out,
    /// Print one JSON object on stdout instead of the human report.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    quiet: Quiet,
}

impl Args {
    /// Flags -> the search job. Reads the files, searches nothing.
    fn job(&self) -> anyhow::Result<PartsJob> {
        let params = self.model.load_or_default()?;
        let catalogue = match &self.catalogue {
            Some(path) => flags::given(Catalogue::from_file(path), "--catalogue")?,
            None => Catalogue::embedded(),
        };
        let mut ideals: Vec<Design> = Vec::new();
        for path in &self.ideal {
            let text = flags::read(path, "--ideal")?;
            ideals.push(Design::from_toml(path, &text).map_err(|e| quote_line(e, &text))?);
        }
        let options = SearchOptions {
            sim: SimOptions::with_dt(self.step.or_default()),
            ..SearchOptions::default()
        };
        Ok(PartsJob {
            materials: if self.material.is_empty() {
                Material::ALL.to_vec()
            } else {
                self.material.clone()
            },
            placements: match self.placement {
                Some(p) => vec![p],
                None => Placement::ALL.to_vec(),
            },
            ideals,
            ..PartsJob::new(params, catalogue, options)
        })
    }
}

/// Runs `trainsweep parts`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let job = args.job()?;
    let result = pipeline::parts(&job, &*args.quiet.observer("parts"))?;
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
