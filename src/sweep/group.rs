//! The counts of one material and placement ([`Group`]) and their fastest feasible design: what
//! a worker counts per batch, the writer merges per chunk, a chunk file's footer records
//! ([`groups_to_footer`]) and a summary adds up.
//!
//! Counts are sums and the fastest design is a minimum under a total order (finish time, then
//! sample id), so merging partial counts gives the same group in any order.

use serde::ser::{SerializeMap, Serializer};
use serde::{Deserialize, Serialize};

use crate::model::{Constraint, Design, Material, Placement, Var, Violations};
use crate::sim::Evaluation;

/// The fastest feasible design of a group.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fastest {
    /// Its design point index.
    pub sample_id: u64,
    /// The design.
    pub design: Design,
    /// Time to the finish line (s).
    pub t_finish_s: f64,
    /// Where it stops (m).
    pub x_stop_m: f64,
    /// Its mass (kg).
    pub mass_kg: f64,
}

impl Fastest {
    fn key(&self) -> (f64, u64) {
        (self.t_finish_s, self.sample_id)
    }

    fn better(a: Option<Fastest>, b: Option<Fastest>) -> Option<Fastest> {
        match (a, b) {
            (Some(x), Some(y)) => Some(if y.key() < x.key() { y } else { x }),
            (x, None) => x,
            (None, y) => y,
        }
    }
}

impl Serialize for Fastest {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(10))?;
        m.serialize_entry("sample_id", &self.sample_id)?;
        m.serialize_entry("t_finish_s", &self.t_finish_s)?;
        for var in Var::ALL {
            m.serialize_entry(var.name(), &self.design.get(var))?;
        }
        m.serialize_entry("x_stop_m", &self.x_stop_m)?;
        m.serialize_entry("mass_kg", &self.mass_kg)?;
        m.end()
    }
}

/// Counts of one material and placement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Group {
    pub material: Material,
    pub placement: Placement,
    /// Designs evaluated.
    pub designs: u64,
    /// Feasible designs.
    pub feasible: u64,
    /// Designs breaking each constraint, in [`Constraint::ALL`] order.
    pub violated: [u64; 8],
    /// The fastest feasible design, if any.
    pub fastest: Option<Fastest>,
    /// Designs screened out before their run (`keep = "feasible"` or `"top"`; see
    /// `screen`): infeasible by a check that needs no integration. Their `finish` and
    /// `track_end` are unknown and not counted, so those two counts are among the
    /// `designs - screened` integrated designs; `wheel_slip` counts the integrated designs that
    /// slip and the screened ones that slip at the start line.
    pub screened: u64,
}

impl Group {
    /// An empty group.
    pub fn new(material: Material, placement: Placement) -> Self {
        Group {
            material,
            placement,
            designs: 0,
            feasible: 0,
            violated: [0; 8],
            fastest: None,
            screened: 0,
        }
    }

    /// Counts `n` screened-out designs with the same violations, known without their run.
    pub fn add_screened_times(&mut self, known: Violations, n: u64) {
        self.designs += n;
        self.screened += n;
        self.count_violations(known.bits(), n);
    }

    #[inline]
    fn count_violations(&mut self, mut b: u8, n: u64) {
        while b != 0 {
            self.violated[b.trailing_zeros() as usize] += n;
            b &= b - 1;
        }
    }

    /// Designs that were integrated (not screened out).
    pub fn integrated(&self) -> u64 {
        self.designs - self.screened
    }

    /// Counts one evaluation (design point `sample_id`).
    #[inline]
    pub fn add(&mut self, e: &Evaluation, sample_id: u64) {
        self.designs += 1;
        let bits = e.violations.bits();
        if bits == 0 {
            self.feasible += 1;
            if let Some(t) = e.outcome.t_finish_s {
                let f = Fastest {
                    sample_id,
                    design: e.design,
                    t_finish_s: t,
                    x_stop_m: e.outcome.x_stop_m,
                    mass_kg: e.derived.mass_kg,
                };
                self.fastest = Fastest::better(self.fastest, Some(f));
            }
        } else {
            self.count_violations(bits, 1);
        }
    }

    /// Adds another partial count of the same group.
    pub fn merge(&mut self, other: &Group) {
        debug_assert_eq!(
            (self.material, self.placement),
            (other.material, other.placement)
        );
        self.designs += other.designs;
        self.feasible += other.feasible;
        for (a, b) in self.violated.iter_mut().zip(other.violated) {
            *a += b;
        }
        self.fastest = Fastest::better(self.fastest, other.fastest);
        self.screened += other.screened;
    }

    /// Feasible share of the designs (0 when there are none).
    pub fn feasible_rate(&self) -> f64 {
        if self.designs == 0 {
            0.0
        } else {
            self.feasible as f64 / self.designs as f64
        }
    }
}

/// A group as one chunk file's footer records it (`trainsweep.groups`, JSON): the chunk's
/// counts, so that a summary can be rebuilt from the files alone, whatever rows they keep.
#[derive(Debug, Serialize, Deserialize)]
struct FooterGroup {
    placement: String,
    designs: u64,
    feasible: u64,
    violated: [u64; 8],
    fastest: Option<FooterFastest>,
    /// Absent when zero (every `keep = "all"` chunk).
    #[serde(default, skip_serializing_if = "is_zero")]
    screened: u64,
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

#[derive(Debug, Serialize, Deserialize)]
struct FooterFastest {
    sample_id: u64,
    t_finish_s: f64,
    x_stop_m: f64,
    mass_kg: f64,
    /// The design variables in `Var::ALL` order.
    design: [f64; 6],
}

/// The footer form of one chunk's groups (one per placement).
pub fn groups_to_footer(groups: &[Group]) -> String {
    let v: Vec<FooterGroup> = groups
        .iter()
        .map(|g| FooterGroup {
            placement: g.placement.name().into(),
            designs: g.designs,
            feasible: g.feasible,
            violated: g.violated,
            fastest: g.fastest.map(|f| FooterFastest {
                sample_id: f.sample_id,
                t_finish_s: f.t_finish_s,
                x_stop_m: f.x_stop_m,
                mass_kg: f.mass_kg,
                design: Var::ALL.map(|v| f.design.get(v)),
            }),
            screened: g.screened,
        })
        .collect();
    serde_json::to_string(&v).expect("groups always serialise")
}

/// Reads the groups of a chunk of `material` back from its footer form.
pub fn groups_from_footer(material: Material, text: &str) -> Result<Vec<Group>, String> {
    let v: Vec<FooterGroup> = serde_json::from_str(text).map_err(|e| e.to_string())?;
    v.into_iter()
        .map(|g| {
            let placement: Placement = g.placement.parse().map_err(|e| format!("{e}"))?;
            Ok(Group {
                material,
                placement,
                designs: g.designs,
                feasible: g.feasible,
                violated: g.violated,
                fastest: g.fastest.map(|f| Fastest {
                    sample_id: f.sample_id,
                    design: Design::from_array(f.design, material, placement),
                    t_finish_s: f.t_finish_s,
                    x_stop_m: f.x_stop_m,
                    mass_kg: f.mass_kg,
                }),
                screened: g.screened,
            })
        })
        .collect()
}

struct Violated<'a>(&'a [u64; 8]);

impl Serialize for Violated<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(8))?;
        for (c, n) in Constraint::ALL.into_iter().zip(self.0) {
            m.serialize_entry(c.name(), n)?;
        }
        m.end()
    }
}

impl Serialize for Group {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(9))?;
        m.serialize_entry("material", self.material.name())?;
        m.serialize_entry("placement", self.placement.name())?;
        m.serialize_entry("designs", &self.designs)?;
        m.serialize_entry("screened", &self.screened)?;
        m.serialize_entry("integrated", &self.integrated())?;
        m.serialize_entry("feasible", &self.feasible)?;
        m.serialize_entry("feasible_rate", &self.feasible_rate())?;
        m.serialize_entry("violations", &Violated(&self.violated))?;
        m.serialize_entry("fastest", &self.fastest)?;
        m.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{evaluate, Params, SimOptions};

    #[test]
    fn merging_partial_counts_in_any_order_gives_the_same_group() {
        let p = Params::default();
        let o = SimOptions::default();
        let mut designs = Vec::new();
        for i in 0..40 {
            let mut d = Design::TABLE4;
            d.tank_radius_m = 0.05 + 0.002 * i as f64;
            d.p0_gauge_pa = 70_000.0 + 3_000.0 * i as f64;
            designs.push(evaluate(&p, &d, &o));
        }
        let fold = |order: &[usize]| {
            let mut g = Group::new(Material::StainlessSteel, Placement::Behind);
            for chunk in order.chunks(7) {
                let mut part = Group::new(Material::StainlessSteel, Placement::Behind);
                for &i in chunk {
                    part.add(&designs[i], i as u64);
                }
                g.merge(&part);
            }
            g
        };
        let forward: Vec<usize> = (0..40).collect();
        let mut g = fold(&forward);
        g.fastest = Some(Fastest {
            sample_id: 17,
            design: designs[3].design,
            t_finish_s: 5.572_101_234_567_89,
            x_stop_m: 0.1 + 0.2,
            mass_kg: std::f64::consts::PI,
        });
        let back = groups_from_footer(g.material, &groups_to_footer(&[g, g])).unwrap();
        assert_eq!(back, vec![g, g], "the footer form round-trips every bit");
        let backward: Vec<usize> = (0..40).rev().collect();
        assert_eq!(fold(&forward), fold(&backward));
        assert_eq!(fold(&forward).designs, 40);
    }
}
