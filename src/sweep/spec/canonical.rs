//! The canonical form of a spec, as stored in Parquet footers: every default filled in and the
//! bounds written out in full ([`Spec::to_toml`]).

use serde::{Deserialize, Serialize};

use super::{Compression, SamplerSpec, Spec};
use crate::model::Bounds;

#[derive(Debug, Serialize, Deserialize)]
struct Canonical {
    name: String,
    sampler: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    samples: Option<u64>,
    seed: u64,
    materials: Vec<String>,
    placements: Vec<String>,
    dt_s: f64,
    confirm_large: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    designs: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    designs_hash: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    design_id: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    grid: Option<CanonicalGrid>,
    bounds: Bounds,
    output: CanonicalOutput,
}

#[derive(Debug, Serialize, Deserialize)]
struct CanonicalGrid {
    tank_length_m: u64,
    tank_radius_m: u64,
    p0_gauge_pa: u64,
    gear_radius_m: u64,
    stroke_m: u64,
    piston_radius_m: u64,
}

#[derive(Debug, Serialize, Deserialize)]
struct CanonicalOutput {
    keep: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    top_k: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    infeasible_k: Option<u64>,
    row_group_rows: u64,
    chunk_rows: u64,
    compression: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    zstd_level: Option<i32>,
    /// Written only when off (the default is on).
    #[serde(skip_serializing_if = "Option::is_none")]
    screen: Option<bool>,
}

impl Spec {
    /// The canonical TOML: every default filled in, the bounds resolved against `model`, and
    /// the output directory left out (it says where the data are, not what they are, so a
    /// moved dataset stays valid and the files do not depend on it). Parsing it gives back the
    /// same sweep (with those bounds as explicit overrides).
    pub fn to_toml(&self, model: &Bounds) -> String {
        let (samples, grid) = match &self.sampler {
            SamplerSpec::Lhs { samples } | SamplerSpec::Sobol { samples } => (Some(*samples), None),
            SamplerSpec::Table { .. } => (None, None),
            SamplerSpec::Grid { levels } => (
                None,
                Some(CanonicalGrid {
                    tank_length_m: levels[0],
                    tank_radius_m: levels[1],
                    p0_gauge_pa: levels[2],
                    gear_radius_m: levels[3],
                    stroke_m: levels[4],
                    piston_radius_m: levels[5],
                }),
            ),
        };
        let (compression, zstd_level) = match self.output.compression {
            Compression::Zstd(l) => ("zstd".to_string(), Some(l)),
            Compression::None => ("none".to_string(), None),
        };
        let (designs, designs_hash, design_id) = match &self.sampler {
            SamplerSpec::Table { table } => (
                Some(table.path().display().to_string()),
                Some(table.hash_hex()),
                Some(table.has_design_id()),
            ),
            _ => (None, None, None),
        };
        let c = Canonical {
            name: self.name.clone(),
            sampler: self.sampler.name().into(),
            samples,
            seed: self.seed,
            materials: self.materials.iter().map(|m| m.name().into()).collect(),
            placements: self.placements.iter().map(|p| p.name().into()).collect(),
            dt_s: self.dt_s,
            confirm_large: self.confirm_large,
            designs,
            designs_hash,
            design_id,
            grid,
            bounds: self.resolve_bounds(model),
            output: CanonicalOutput {
                keep: self.output.keep.name().into(),
                top_k: self.output.keep.top_k(),
                infeasible_k: (self.output.infeasible_k > 0).then_some(self.output.infeasible_k),
                row_group_rows: self.output.row_group_rows,
                chunk_rows: self.output.chunk_rows,
                compression,
                zstd_level,
                screen: (!self.output.screen).then_some(false),
            },
        };
        toml::to_string(&c).expect("a spec always serialises")
    }
}
