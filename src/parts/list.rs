//! The parts list of a realistic train (handout item 6): each part's size, vendor, part number,
//! estimated price and source, and the total, as a markdown table or JSON.
//!
//! The tube's price is its price per metre times the cut length; the rack's is the price of the
//! length sold (it is cut to the stroke). Unknown prices are left out of the total and counted,
//! so a total is never presented as complete when it is not.
//!
//! ```
//! use trainsweep::parts::{Catalogue, PartRow, PartsList};
//! let cat = Catalogue::embedded();
//! let list = PartsList::new(vec![
//!     PartRow::new("tube", "NPS 4 Sch 40".into(), &cat.tubes[0].listing, Some(4.5)),
//!     PartRow::new("pinion", "module 0.5, 20 teeth".into(), &cat.pinions[0].listing, None),
//! ]);
//! assert_eq!(list.total_usd, 4.5);
//! assert_eq!(list.unpriced, 1);
//! assert!(list.to_markdown().contains("| **total** |"));
//! ```

use serde::Serialize;

use super::catalogue::{mm, Listing};
use super::search::{RealisticTrain, SearchReport};
use crate::view::Table;

/// One line of the parts list.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PartRow {
    /// "tube", "pneumatic cylinder", "pinion", "rack".
    pub part: String,
    /// Size and how it is cut.
    pub size: String,
    /// Vendor (may be empty or an example such as "e.g. McMaster-Carr").
    pub vendor: String,
    /// Empty when not known for certain.
    pub part_number: String,
    /// How many of the part to buy.
    pub quantity: u32,
    /// Price of this line (USD).
    pub price_usd: Option<f64>,
    /// Whether the price is an estimate rather than a quoted price.
    pub price_is_estimate: bool,
    /// Where the size comes from: a standard, or "vendor catalogue (estimate)".
    pub source: String,
}

impl PartRow {
    /// One of a part: its kind, size and price, and what its catalogue entry says of it.
    pub fn new(part: &str, size: String, listing: &Listing, price_usd: Option<f64>) -> Self {
        PartRow {
            part: part.into(),
            size,
            vendor: listing.vendor.clone(),
            part_number: listing.part_number.clone(),
            quantity: 1,
            price_usd,
            price_is_estimate: listing.price_is_estimate,
            source: listing.source.clone(),
        }
    }
}

/// The parts list with its total.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PartsList {
    /// One row per part: tube, cylinder, pinion, rack.
    pub rows: Vec<PartRow>,
    /// Sum of the known prices (USD).
    pub total_usd: f64,
    /// Rows without a price.
    pub unpriced: usize,
    /// Whether any price in the total is an estimate.
    pub total_is_estimate: bool,
}

impl PartsList {
    /// A list from its rows; the total is the sum of the known prices.
    pub fn new(rows: Vec<PartRow>) -> Self {
        let total_usd = rows.iter().filter_map(|r| r.price_usd).sum();
        let unpriced = rows.iter().filter(|r| r.price_usd.is_none()).count();
        let total_is_estimate = rows
            .iter()
            .any(|r| r.price_usd.is_some() && r.price_is_estimate);
        PartsList {
            rows,
            total_usd,
            unpriced,
            total_is_estimate,
        }
    }

    /// The parts list of a realistic train.
    pub fn from_train(train: &RealisticTrain) -> Self {
        let t = &train.parts.tube;
        let c = &train.parts.cylinder;
        let g = &train.parts.pinion;
        let r = &train.parts.rack;
        let tube_size = format!(
            "{}; cut to {} mm (sold up to {} m)",
            t.describe(),
            mm(train.tank_length_m),
            t.max_length_m
        );
        let cyl_len = match c.dead_length_m {
            Some(_) => format!("retracted length {} mm", mm(train.assembly.piston_length_m)),
            None => format!(
                "length unknown, modelled as {} mm",
                mm(train.assembly.piston_length_m)
            ),
        };
        let mut rows = vec![
            PartRow::new(
                "tube (tank)",
                tube_size,
                &t.listing,
                t.price_usd_per_m.map(|p| p * train.tank_length_m),
            ),
            PartRow::new(
                "pneumatic cylinder",
                format!("{}; {cyl_len}", c.describe()),
                &c.listing,
                c.price_usd,
            ),
            PartRow::new("pinion", g.describe(), &g.listing, g.price_usd),
            PartRow::new(
                "rack",
                format!("{}; cut to the stroke, {} mm", r.describe(), mm(c.stroke_m)),
                &r.listing,
                r.price_usd,
            ),
        ];
        for row in &mut rows {
            if row.vendor.is_empty() {
                row.vendor = "-".into();
            }
        }
        PartsList::new(rows)
    }

    /// The list as a markdown table, with a total row and a note on estimates and gaps.
    pub fn to_markdown(&self) -> String {
        let cell = |s: &str| if s.is_empty() { "-" } else { s }.to_string();
        let price = |p: Option<f64>, est: bool| match p {
            Some(v) if est => format!("~{v:.2} (est.)"),
            Some(v) => format!("{v:.2}"),
            None => "-".into(),
        };
        let header = [
            "part",
            "size",
            "vendor",
            "part number",
            "qty",
            "price (USD)",
            "source",
        ];
        let mut t = Table::new(&header).right_align(4).right_align(5);
        for r in &self.rows {
            t.row([
                cell(&r.part),
                cell(&r.size),
                cell(&r.vendor),
                cell(&r.part_number),
                r.quantity.to_string(),
                price(r.price_usd, r.price_is_estimate),
                cell(&r.source),
            ]);
        }
        let mut s = t.to_markdown();
        s.push_str(&format!(
            "| **total** | | | | | **{}** | |\n",
            price(Some(self.total_usd), self.total_is_estimate)
        ));
        let mut notes = Vec::new();
        if self.total_is_estimate {
            notes.push("Prices marked (est.) are rough estimates, not quotes.".to_string());
        }
        if self.unpriced > 0 {
            notes.push(format!(
                "{} part(s) without a known price are not in the total.",
                self.unpriced
            ));
        }
        if self.rows.iter().any(|r| r.part_number.is_empty()) {
            notes.push(
                "Part numbers are left empty where not known for certain: order by size from \
                 the vendor."
                    .into(),
            );
        }
        notes.push("Not listed: end caps, wheels and axles, fittings and the valve.".into());
        s.push('\n');
        s.push_str(&notes.join(" "));
        s.push('\n');
        s
    }

    /// The list as JSON.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
    }
}

/// One row per search: material, placement, finish time, stop, pressure, what sets it, tank
/// length and the three main parts (`-` where nothing is feasible).
fn summary_rows(reports: &[SearchReport]) -> Vec<[String; 10]> {
    reports
        .iter()
        .map(|r| match &r.best {
            Some(t) => [
                r.material.to_string(),
                r.placement.to_string(),
                format!("{:.4}", t.t_finish_s()),
                format!("{:.3}", t.evaluation.outcome.x_stop_m),
                format!("{:.1}", t.p0_gauge_pa / 1e3),
                t.pressure_limit.name().to_string(),
                format!("{:.1}", t.tank_length_m * 1e3),
                t.parts.tube.describe(),
                t.parts.cylinder.describe(),
                t.parts.pinion.describe(),
            ],
            None => {
                let mut row: [String; 10] = std::array::from_fn(|_| "-".to_string());
                row[0] = r.material.to_string();
                row[1] = r.placement.to_string();
                row[5] = "none feasible".into();
                row
            }
        })
        .collect()
}

const SUMMARY_HEADER: [&str; 10] = [
    "material",
    "placement",
    "t_finish_s",
    "x_stop_m",
    "P0_kPa",
    "set_by",
    "L_t_mm",
    "tube",
    "cylinder",
    "pinion",
];

/// The searches as a table: the fastest realistic train of each material and placement.
pub fn summary_table(reports: &[SearchReport]) -> Table {
    let mut t = Table::new(&SUMMARY_HEADER)
        .right_align(2)
        .right_align(3)
        .right_align(4)
        .right_align(6);
    for row in summary_rows(reports) {
        t.row(row);
    }
    t
}
