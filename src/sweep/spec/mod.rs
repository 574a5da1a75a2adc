//! Sweep specs: the TOML files in `sweeps/`, parsed, validated and resolved.
//!
//! Parsing goes through a "raw" form in which every value carries its byte span
//! ([`toml::Spanned`]), so that a semantic error (a reversed range, zero samples, an unknown
//! material) names the file, line and column, the key and the value, just like a syntax error
//! does. Unknown keys are refused by serde with the list of valid ones.
//!
//! The resolved [`Spec`] serialises back to a canonical TOML ([`Spec::to_toml`]): every default
//! filled in and the bounds written out in full, so the copy kept in each Parquet footer is a
//! spec file that reproduces the dataset on its own.
//!
//! ```toml
//! name = "example"
//! sampler = "lhs"          # or "sobol", "grid"
//! samples = 10000          # lhs, sobol: designs per material and placement
//! seed = 1
//! materials = ["pvc", "aluminum_6061"]   # default: all seven
//! placements = ["behind"]                # default: both
//! [bounds]                 # overrides of the model's (Table 2) ranges
//! p0_gauge_pa = [150000, 200000]
//! [output]
//! dir = "out/example"
//! keep = "feasible"        # or "all", or "top" (with top_k = 100, and infeasible_k = 0)
//! ```
//!
//! One file per part of the spec: `raw` (the form as written, and errors that point into it),
//! `sampler` (`sampler`, `samples`, `[grid]`, the design table's keys), `keys` (the other
//! top-level keys), `bounds` (`[bounds]`), `output` (`[output]`) and `canonical` (the form
//! stored in footers).

mod bounds;
mod canonical;
mod keys;
mod output;
mod raw;
mod sampler;

pub use crate::store::Compression;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use raw::{takes, Located, RawSpec};

use crate::error::{Error, Result};
use crate::model::{Bounds, Material, Placement, Range, Var};
use crate::sample::DesignTable;

/// Sweeps with more rows than this need `--yes` or `confirm_large = true`.
pub const LARGE_SWEEP_ROWS: u64 = 10_000_000_000;

/// Default rows per Parquet row group: 262,144, about 28 MB of compressed pages in a
/// `keep = "all"` file. The writer holds a row group's pages until it is closed, so this sets
/// the memory; at this size the allocator can keep the freed pages for the next row group
/// instead of handing them back to the operating system (see `store::TRIM_AFTER_BYTES`), which
/// saves the page faults. Groups of a million rows took twice the memory (about 200 MB) and
/// 8 % more CPU per row for the same data; the files are as small (the blocks of rows that
/// repeat, see `plan`, are much shorter than a row group).
pub const DEFAULT_ROW_GROUP_ROWS: u64 = 1 << 18;

/// Default designs per chunk; each chunk is one Parquet file.
pub const DEFAULT_CHUNK_ROWS: u64 = 1 << 22;

/// Default zstd level: -1, zstd's fastest mode short of dropping compression. Sweep data
/// compress about 2:1 through the blocks of rows that repeat (see `plan`), which every level
/// finds; what levels 1 and up add is Huffman coding of the literal bytes, the random digits
/// of the floats, which saves about 6 % of the bytes and cost about 12 % of a `keep = "all"`
/// sweep's CPU. Higher levels are slower still for little gain (see benches/sweep.rs).
pub const DEFAULT_ZSTD_LEVEL: i32 = -1;

/// Allowed zstd levels: zstd's fast modes (negative) up to its strongest.
pub const ZSTD_LEVELS: std::ops::RangeInclusive<i64> = -50..=22;

/// Which sampler, with its size.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SamplerSpec {
    /// A mixed-radix grid: levels per variable, in [`Var::ALL`] order.
    Grid { levels: [u64; 6] },
    /// A Latin hypercube of `samples` designs.
    Lhs { samples: u64 },
    /// The first `samples` points of a scrambled Sobol sequence.
    Sobol { samples: u64 },
    /// The rows of a design table (`designs = "PATH"`), read and checked.
    Table { table: Arc<DesignTable> },
}

impl SamplerSpec {
    /// `grid`, `lhs` or `sobol`.
    pub fn name(&self) -> &'static str {
        match self {
            SamplerSpec::Grid { .. } => "grid",
            SamplerSpec::Lhs { .. } => "lhs",
            SamplerSpec::Sobol { .. } => "sobol",
            SamplerSpec::Table { .. } => "table",
        }
    }

    /// The `samples` key of the samplers sized by it.
    pub fn samples(&self) -> Option<u64> {
        match self {
            SamplerSpec::Lhs { samples } | SamplerSpec::Sobol { samples } => Some(*samples),
            SamplerSpec::Grid { .. } | SamplerSpec::Table { .. } => None,
        }
    }

    /// Design points per material and placement, without overflow.
    fn designs_u128(&self) -> u128 {
        match self {
            SamplerSpec::Lhs { samples } | SamplerSpec::Sobol { samples } => *samples as u128,
            SamplerSpec::Table { table } => table.len() as u128,
            SamplerSpec::Grid { levels } => levels
                .iter()
                .fold(1u128, |a, &n| a.saturating_mul(n as u128)),
        }
    }
}

/// Which rows the dataset keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Keep {
    /// Every evaluated design.
    All,
    /// Only the feasible ones.
    Feasible,
    /// In each chunk file, the `k` fastest feasible designs of each placement. A design in the
    /// `k` fastest of its material and placement over the whole sweep is in the `k` fastest of
    /// its chunk, so the union of the files holds the exact top `k` of every group.
    Top(u64),
}

/// Default `output.top_k` of `keep = "top"`.
pub const DEFAULT_TOP_K: u64 = 100;

impl Keep {
    /// `all`, `feasible` or `top`.
    pub fn name(self) -> &'static str {
        match self {
            Keep::All => "all",
            Keep::Feasible => "feasible",
            Keep::Top(_) => "top",
        }
    }

    /// `k` of `keep = "top"`.
    pub fn top_k(self) -> Option<u64> {
        match self {
            Keep::Top(k) => Some(k),
            _ => None,
        }
    }
}

impl std::str::FromStr for Keep {
    type Err = String;

    /// `all`, `feasible` or `top` (with the default `top_k`).
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "all" => Ok(Keep::All),
            "feasible" => Ok(Keep::Feasible),
            "top" => Ok(Keep::Top(DEFAULT_TOP_K)),
            other => Err(format!(
                "{other:?} is not known; use one of: all, feasible, top"
            )),
        }
    }
}

impl serde::Serialize for Keep {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> serde::Deserialize<'de> for Keep {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        String::deserialize(d)?
            .parse()
            .map_err(serde::de::Error::custom)
    }
}

/// The `[output]` table, resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputSpec {
    /// The dataset directory.
    pub dir: PathBuf,
    /// Which rows to write.
    pub keep: Keep,
    /// `keep = "top"` only: also the `infeasible_k` least infeasible designs of each placement
    /// in each chunk (by the normalised violation that ranks refinement's fallback candidates,
    /// ties by sample id), so that a group with no feasible sample still has its closest
    /// misses. 0 (the default): none.
    pub infeasible_k: u64,
    /// Rows per Parquet row group.
    pub row_group_rows: u64,
    /// Designs evaluated per chunk (one file per chunk; with `keep = "feasible"` the file holds
    /// only the feasible ones).
    pub chunk_rows: u64,
    /// Page compression.
    pub compression: Compression,
    /// With `keep = "feasible"` or `"top"`: do not integrate designs known to be infeasible
    /// before their run (exact screening; default on). Off, every design is integrated, so
    /// the `finish` and `track_end` counts cover every design.
    pub screen: bool,
}

impl OutputSpec {
    /// What the Parquet writer needs of it: the spec converts into the store's configuration,
    /// so `store/` depends on nothing above it.
    pub fn writer_config(&self) -> crate::store::WriterConfig {
        crate::store::WriterConfig {
            compression: self.compression,
            row_group_rows: self.row_group_rows,
        }
    }
}

/// A validated sweep spec.
#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    /// The sweep's name (default: the file name without `.toml`).
    pub name: String,
    /// The sampler and its size.
    pub sampler: SamplerSpec,
    /// The seed of the Latin hypercube or of the Sobol scramble (unused by the grid).
    pub seed: u64,
    /// Materials, in Table 3 order, each once.
    pub materials: Vec<Material>,
    /// Placements, `behind` before `underneath`, each once.
    pub placements: Vec<Placement>,
    /// RK4 step (s).
    pub dt_s: f64,
    /// Run even when the sweep has more than `LARGE_SWEEP_ROWS` rows.
    pub confirm_large: bool,
    /// Per-variable overrides of the model's bounds, in [`Var::ALL`] order.
    pub bounds: [Option<Range>; 6],
    /// Where and how to write.
    pub output: OutputSpec,
    /// The file the spec came from (for messages).
    pub path: PathBuf,
    /// Location of the key that sizes the sweep (`samples` or `[grid]`), for the size check.
    size_at: (usize, usize),
    /// Location of `dt_s` (line, column) when the spec sets it, for the check of the step
    /// against the model's time limit.
    dt_s_at: Option<(usize, usize)>,
    /// The model file the sweep runs with (`--model`), when not the built-in model: for
    /// messages only.
    pub model_file: Option<PathBuf>,
    /// Evaluate table rows outside the bounds (`--allow-out-of-bounds`) instead of refusing
    /// them. A run option, not part of the spec's identity: the data do not depend on it.
    pub allow_out_of_bounds: bool,
}

/// `1400000` as `1,400,000`.
pub(crate) fn thousands(n: u128) -> String {
    let s = n.to_string();
    let mut out = String::with_capacity(s.len() + s.len() / 3);
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

impl Spec {
    /// How messages name the spec's step together with the model it is checked against:
    /// `spec.toml:9:8: dt_s (with --model m.toml)`, or, when the spec leaves the step out,
    /// `--model m.toml with spec.toml's default dt_s`.
    pub fn dt_field(&self) -> String {
        let path = self.path.display();
        match (self.dt_s_at, &self.model_file) {
            (Some((line, col)), Some(m)) => {
                format!("{path}:{line}:{col}: dt_s (with --model {})", m.display())
            }
            (Some((line, col)), None) => format!("{path}:{line}:{col}: dt_s"),
            (None, Some(m)) => format!("--model {} with {path}'s default dt_s", m.display()),
            (None, None) => format!("{path}'s default dt_s"),
        }
    }

    /// Reads and validates a spec file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::from_toml(path, &text)
    }

    /// Parses and validates spec TOML; `path` names the file in messages and gives the default
    /// name.
    pub fn from_toml(path: &Path, text: &str) -> Result<Self> {
        let raw: RawSpec =
            toml::from_str(text).map_err(|e| Error::toml_keyed(path, text, &e, &takes))?;
        let loc = Located { path, text };
        // In this order, so that a spec with several mistakes is told about the same one first.
        let name = keys::name(&loc, raw.name.as_ref(), path)?;
        let sampler = sampler::parse(&loc, &raw, path)?;
        let size_at = sampler::size_at(&loc, &raw);
        let seed = keys::seed(&loc, raw.seed.as_ref())?;
        let (materials, placements) = keys::materials_and_placements(&loc, &raw)?;
        let dt_s = keys::dt_s(&loc, raw.dt_s.as_ref())?;
        let bounds = bounds::parse(&loc, raw.bounds.as_ref())?;
        let output = output::parse(&loc, raw.output.as_ref(), &name)?;
        Ok(Spec {
            name,
            sampler,
            seed,
            materials,
            placements,
            dt_s,
            confirm_large: raw.confirm_large.unwrap_or(false),
            bounds,
            output,
            path: path.to_path_buf(),
            size_at,
            dt_s_at: raw.dt_s.as_ref().map(|d| loc.at(d.span())),
            model_file: None,
            allow_out_of_bounds: false,
        })
    }

    /// Design points per material and placement.
    pub fn designs(&self) -> u64 {
        u64::try_from(self.sampler.designs_u128()).unwrap_or(u64::MAX)
    }

    /// Rows of the whole sweep: designs x materials x placements (saturating).
    pub fn rows(&self) -> u128 {
        self.sampler
            .designs_u128()
            .saturating_mul(self.materials.len() as u128)
            .saturating_mul(self.placements.len() as u128)
    }

    /// Refuses sweeps too large to index, and sweeps over `LARGE_SWEEP_ROWS` rows unless
    /// `confirmed` (`--yes`) or the spec sets `confirm_large = true`.
    pub fn check_size(&self, confirmed: bool) -> Result<()> {
        let rows = self.rows();
        let (line, column) = self.size_at;
        let err = |message: String| Error::Toml {
            path: self.path.clone(),
            line,
            column,
            message,
        };
        let what = format!(
            "{} designs x {} materials x {} placements",
            thousands(self.sampler.designs_u128()),
            self.materials.len(),
            self.placements.len()
        );
        if rows > (u64::MAX / 4) as u128 {
            return Err(err(format!(
                "this sweep has {what}, more rows than trainsweep can index; make it smaller"
            )));
        }
        if rows > LARGE_SWEEP_ROWS as u128 && !(confirmed || self.confirm_large) {
            return Err(err(format!(
                "this sweep runs {} designs ({what}), more than {}; pass --yes or set \
                 confirm_large = true in the spec to run it",
                thousands(rows),
                thousands(LARGE_SWEEP_ROWS as u128)
            )));
        }
        Ok(())
    }

    /// The sweep's bounds: the model's, with this spec's overrides applied.
    pub fn resolve_bounds(&self, model: &Bounds) -> Bounds {
        let mut b = *model;
        for (v, var) in Var::ALL.into_iter().enumerate() {
            if let Some(r) = self.bounds[v] {
                *b.get_mut(var) = r;
            }
        }
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::DEFAULT_DT_S;
    use crate::store::dataset::toml_differences;

    fn parse(text: &str) -> Result<Spec> {
        Spec::from_toml(Path::new("s.toml"), text)
    }

    fn err(text: &str) -> String {
        parse(text).unwrap_err().to_string()
    }

    #[test]
    fn a_key_set_twice_is_named() {
        let e = err("sampler = \"lhs\"\nsamples = 10\nsamples = 11\n");
        assert!(
            e.contains(":3:1: samples is set twice (duplicate key)"),
            "{e}"
        );
        let e = err("sampler = \"lhs\"\nsamples = 10\n[output]\nkeep = \"all\"\nkeep = \"top\"\n");
        assert!(e.contains(":5:1: keep is set twice"), "{e}");
        let e = err(
            "sampler = \"lhs\"\nsamples = 10\n[output]\nkeep = \"all\"\n[output]\nzstd_level = 3\n",
        );
        assert!(
            e.contains("[output] appears twice (duplicate table); merge the two"),
            "{e}"
        );
    }

    #[test]
    fn infeasible_k_needs_keep_top_and_a_range_and_enters_the_canonical_form() {
        let base = "sampler = \"lhs\"\nsamples = 10\n[output]\n";
        let e = err(&format!("{base}infeasible_k = 5\n"));
        assert!(
            e.contains("output.infeasible_k = 5 only applies to keep = \"top\""),
            "{e}"
        );
        let e = err(&format!("{base}keep = \"top\"\ninfeasible_k = -1\n"));
        assert!(
            e.contains("output.infeasible_k = -1 must be in 0 ..= 1000000"),
            "{e}"
        );
        let s = parse(&format!("{base}keep = \"top\"\ninfeasible_k = 7\n")).unwrap();
        assert_eq!(s.output.infeasible_k, 7);
        let canon = s.to_toml(&Bounds::default());
        assert!(canon.contains("infeasible_k = 7"), "{canon}");
        let plain = parse(&format!("{base}keep = \"top\"\n")).unwrap();
        assert!(!plain.to_toml(&Bounds::default()).contains("infeasible_k"));
    }

    #[test]
    fn a_minimal_lhs_spec_fills_in_every_default() {
        let s = parse("sampler = \"lhs\"\nsamples = 10\n").unwrap();
        assert_eq!(s.name, "s");
        assert_eq!(s.sampler, SamplerSpec::Lhs { samples: 10 });
        assert_eq!(s.seed, 0);
        assert_eq!(s.materials, Material::ALL);
        assert_eq!(s.placements, Placement::ALL);
        assert_eq!(s.dt_s, DEFAULT_DT_S);
        assert_eq!(s.output.dir, PathBuf::from("out/s"));
        assert_eq!(s.output.keep, Keep::All);
        assert_eq!(s.output.compression, Compression::Zstd(-1));
        assert_eq!(s.output.row_group_rows, 262_144);
        assert_eq!(s.rows(), 140);
    }

    #[test]
    fn an_unknown_key_is_refused_with_the_valid_ones() {
        let msg = err("sampler = \"lhs\"\nsamples = 1\nsample = 3\n");
        assert!(
            msg.starts_with("s.toml:3:1: unknown field `sample`"),
            "{msg}"
        );
        assert!(
            msg.contains("`samples`") && msg.contains("`materials`"),
            "{msg}"
        );
        let msg = err("sampler = \"lhs\"\nsamples = 1\n[output]\nkeeps = \"all\"\n");
        assert!(
            msg.starts_with("s.toml:4:1: unknown field `keeps`"),
            "{msg}"
        );
    }

    #[test]
    fn a_value_of_the_wrong_type_names_the_key_what_it_takes_and_an_example() {
        assert_eq!(
            err("sampler = \"lhs\"\nsamples = \"lots\"\n"),
            "s.toml:2:11: samples = \"lots\" is a string, but samples takes an integer, at \
             least 1 (designs per material and placement); write it as, for example, \
             samples = 2000"
        );
        let cases = [
            ("seed = 1.5", "seed takes an integer, 0 or more"),
            ("dt_s = \"fast\"", "dt_s takes a number of seconds above 0"),
            (
                "materials = [\"pvc\", 3]",
                "materials takes a list of material names",
            ),
            (
                "[output]\nkeep = 5",
                "output.keep takes \"all\", \"feasible\" or \"top\"",
            ),
            (
                "[output]\nzstd_level = \"max\"",
                "output.zstd_level takes an integer in -50",
            ),
            ("[output]\nscreen = 1", "output.screen takes true or false"),
            (
                "[grid]\nstroke_m = 2.5",
                "grid.stroke_m takes an integer number of levels",
            ),
            (
                "[bounds]\nstroke_m = 0.1",
                "bounds.stroke_m takes a list of two numbers",
            ),
        ];
        for (line, want) in cases {
            let msg = err(&format!("sampler = \"lhs\"\nsamples = 1\n{line}\n"));
            assert!(
                msg.contains(want) && msg.contains("for example"),
                "{line}: {msg}"
            );
        }
        // Every key a spec can hold has its entry.
        let top = [
            "name",
            "sampler",
            "samples",
            "seed",
            "materials",
            "placements",
            "dt_s",
            "confirm_large",
            "designs",
            "designs_hash",
            "design_id",
        ];
        let output = [
            "dir",
            "keep",
            "top_k",
            "infeasible_k",
            "row_group_rows",
            "chunk_rows",
            "compression",
            "zstd_level",
            "screen",
        ];
        let keys = top.iter().map(|k| k.to_string()).chain(
            output.iter().map(|k| format!("output.{k}")).chain(
                Var::ALL
                    .iter()
                    .flat_map(|v| [format!("grid.{}", v.name()), format!("bounds.{}", v.name())]),
            ),
        );
        for k in keys {
            assert!(takes(&k).is_some(), "{k}");
        }
    }

    #[test]
    fn zero_samples_name_the_line_key_and_value() {
        assert_eq!(
            err("sampler = \"lhs\"\n\nsamples = 0\n"),
            "s.toml:3:11: samples = 0 must be at least 1 (designs per material and placement)"
        );
    }

    #[test]
    fn a_reversed_bound_names_the_line_key_and_value() {
        assert_eq!(
            err("sampler = \"lhs\"\nsamples = 5\n[bounds]\nstroke_m = [0.5, 0.1]\n"),
            "s.toml:4:12: bounds.stroke_m = [0.5, 0.1] is reversed (lo > hi); give [lo, hi] \
             with 0 < lo <= hi in m"
        );
    }

    #[test]
    fn an_empty_bound_is_refused() {
        assert_eq!(
            err("sampler = \"lhs\"\nsamples = 5\n[bounds]\np0_gauge_pa = []\n"),
            "s.toml:4:15: bounds.p0_gauge_pa = [] is empty; give [lo, hi] in Pa"
        );
    }

    #[test]
    fn zero_grid_levels_name_the_variable() {
        let text = "sampler = \"grid\"\n[grid]\ntank_length_m = 2\ntank_radius_m = 0\n\
                    p0_gauge_pa = 2\ngear_radius_m = 2\nstroke_m = 2\npiston_radius_m = 2\n";
        assert_eq!(
            err(text),
            "s.toml:4:17: grid.tank_radius_m = 0 must be at least 1 level"
        );
    }

    #[test]
    fn a_grid_must_give_every_variable() {
        let msg = err("sampler = \"grid\"\n[grid]\ntank_length_m = 2\n");
        assert!(msg.contains("grid.tank_radius_m is missing"), "{msg}");
    }

    #[test]
    fn an_unknown_material_names_the_line_and_lists_the_valid_ones() {
        assert_eq!(
            err("sampler = \"lhs\"\nsamples = 5\nmaterials = [\"pvc\", \"wood\"]\n"),
            "s.toml:3:21: materials: material = \"wood\" is not known; use one of: pvc, \
             acrylic, galvanized_steel, stainless_steel, titanium, copper, aluminum_6061"
        );
    }

    #[test]
    fn an_unknown_sampler_lists_the_valid_ones() {
        assert_eq!(
            err("sampler = \"halton\"\n"),
            "s.toml:1:11: sampler = \"halton\" is not known; use one of: grid, lhs, sobol, table"
        );
    }

    #[test]
    fn a_sobol_spec_is_sized_by_samples_and_limited_to_two_to_the_32() {
        let s = parse("sampler = \"sobol\"\nsamples = 1024\nseed = 3\n").unwrap();
        assert_eq!(s.sampler, SamplerSpec::Sobol { samples: 1024 });
        assert_eq!(s.rows(), 1024 * 14);
        let canon = s.to_toml(&Bounds::default());
        assert_eq!(parse(&canon).unwrap().sampler, s.sampler);
        assert_eq!(
            err("sampler = \"sobol\"\nsamples = 4294967297\n"),
            "s.toml:2:11: samples = 4294967297 is more than a Sobol sequence of 32-bit \
             fractions serves (2^32 = 4294967296); use at most that, or sampler = \"lhs\""
        );
        assert!(parse("sampler = \"sobol\"\nsamples = 4294967296\nconfirm_large = true\n").is_ok());
        assert_eq!(
            err("sampler = \"sobol\"\n"),
            "s.toml:1:11: sampler = \"sobol\" needs samples = N (designs per material and \
             placement)"
        );
    }

    #[test]
    fn a_sweep_over_ten_billion_designs_needs_confirmation() {
        let s = parse("sampler = \"lhs\"\nsamples = 1000000000\n").unwrap();
        let msg = s.check_size(false).unwrap_err().to_string();
        assert_eq!(
            msg,
            "s.toml:2:11: this sweep runs 14,000,000,000 designs (1,000,000,000 designs x 7 \
             materials x 2 placements), more than 10,000,000,000; pass --yes or set \
             confirm_large = true in the spec to run it"
        );
        assert!(s.check_size(true).is_ok());
        let s = parse("sampler = \"lhs\"\nsamples = 1000000000\nconfirm_large = true\n").unwrap();
        assert!(s.check_size(false).is_ok());
    }

    #[test]
    fn materials_are_put_in_table_order_and_aliases_resolve() {
        let s =
            parse("sampler = \"lhs\"\nsamples = 5\nmaterials = [\"copper\", \"PVC\"]\n").unwrap();
        assert_eq!(s.materials, [Material::Pvc, Material::Copper]);
        let msg = err("sampler = \"lhs\"\nsamples = 5\nmaterials = [\"cu\", \"copper\"]\n");
        assert!(msg.contains("\"copper\" is listed twice"), "{msg}");
    }

    #[test]
    fn the_canonical_toml_parses_back_to_the_same_sweep() {
        let text = "name = \"x\"\nsampler = \"grid\"\nseed = 4\nplacements = [\"underneath\"]\n\
                    dt_s = 0.005\n[grid]\ntank_length_m = 2\ntank_radius_m = 3\n\
                    p0_gauge_pa = 4\ngear_radius_m = 1\nstroke_m = 2\npiston_radius_m = 2\n\
                    [bounds]\nstroke_m = [0.2, 0.3]\n[output]\nkeep = \"feasible\"\n\
                    zstd_level = 3\n";
        let s = parse(text).unwrap();
        let model = Bounds::default();
        let canon = s.to_toml(&model);
        let back = parse(&canon).unwrap();
        assert_eq!(back.to_toml(&model), canon);
        assert_eq!(back.resolve_bounds(&model), s.resolve_bounds(&model));
        assert_eq!(back.sampler, s.sampler);
        assert_eq!(back.output, s.output);
        assert!(!canon.contains("dir ="), "{canon}");
        assert!(toml_differences(&canon, &back.to_toml(&model), &[]).is_empty());
    }

    #[test]
    fn differences_name_each_changed_key_with_both_values() {
        let a = "seed = 1\nsamples = 5\n[output]\ndir = \"a\"\n";
        let b = "seed = 2\nsamples = 5\n[output]\ndir = \"b\"\n";
        assert_eq!(
            toml_differences(a, b, &["output.dir"]),
            ["seed: 1 -> 2".to_string()]
        );
    }
}
