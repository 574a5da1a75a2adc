//! The catalogue of real parts: tubes, pneumatic cylinders, pinions and racks, read from TOML
//! or CSV with every error naming the file, the line, the column and the field.
//!
//! # Format
//!
//! TOML: four arrays of tables, `[[tube]]`, `[[cylinder]]`, `[[pinion]]` and `[[rack]]`.
//! CSV: one part a row, a header row naming the columns, a `kind` column (`tube`, `cylinder`,
//! `pinion`, `rack`) and the same field names as the TOML keys; an empty cell is an absent
//! field; a cell in double quotes may hold commas, newlines and `""` (one quote); lines
//! starting with `#` are comments; list fields (`strokes_mm`, `teeth`) separate their values
//! with `;`. Lengths are given in mm or in inches (exactly one of the pair).
//!
//! | kind | required | optional |
//! |---|---|---|
//! | tube | `material`, `outer_diameter_mm`/`_in`, `wall_mm`/`_in`, `max_length_m`/`_ft`, `source` | `designation`, `vendor`, `part_number`, `price_usd_per_m`, `price_is_estimate`, `note` |
//! | cylinder | `bore_mm`, `stroke_mm` or `strokes_mm` (a list), `source` | `dead_length_mm` (retracted length minus stroke), `body_width_mm`, `mass_kg`, `designation`, `vendor`, `part_number`, `price_usd`, `price_is_estimate`, `note` |
//! | pinion | `module_mm` or `diametral_pitch`, `teeth` (one or a list), `source` | `pressure_angle_deg` (20), `designation`, `vendor`, `part_number`, `price_usd`, `price_is_estimate`, `note` |
//! | rack | `module_mm` or `diametral_pitch`, `length_mm`/`_in` (longest sold), `source` | `pressure_angle_deg` (20), `designation`, `vendor`, `part_number`, `price_usd`, `price_is_estimate`, `note` |
//!
//! A list (`strokes_mm = [100, 125]`, `teeth = [12, 16]`) expands into one part per value; a
//! `part_number` names one part, so it is refused on a list. A price is an estimate unless
//! `price_is_estimate = false`. `docs/parts.md` describes the embedded catalogue's sources.
//!
//! ```
//! use std::path::Path;
//! use trainsweep::parts::Catalogue;
//! let text = "[[tube]]\nmaterial = \"pvc\"\nouter_diameter_in = 4.5\nwall_in = 0.237\n\
//!             max_length_m = 6.1\nsource = \"ASTM D1785\"\n";
//! let cat = Catalogue::from_toml(Path::new("c.toml"), text).unwrap();
//! assert!((cat.tubes[0].outer_diameter_m - 0.1143).abs() < 1e-12);
//!
//! let bad = text.replace("wall_in = 0.237", "wall_in = -1");
//! let err = Catalogue::from_toml(Path::new("c.toml"), &bad).unwrap_err();
//! assert_eq!(
//!     err.to_string(),
//!     "c.toml:4:11: tube.wall_in = -1: must be a finite number greater than 0"
//! );
//! ```

use std::fmt;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::error::{line_col, Error, Result};
use crate::model::Material;

/// One inch in metres.
pub const INCH_M: f64 = 0.0254;
/// One foot in metres.
pub const FOOT_M: f64 = 0.3048;

/// The embedded catalogue's text (`data/catalogue.toml`).
pub const EMBEDDED_TOML: &str = include_str!("../../data/catalogue.toml");
/// The name the embedded catalogue goes by in messages and reports.
pub const EMBEDDED_NAME: &str = "data/catalogue.toml (embedded)";

/// A tube or pipe that becomes the tank.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tube {
    /// Tube material; sets its density.
    pub material: Material,
    /// Outer diameter (m).
    pub outer_diameter_m: f64,
    /// Wall thickness (m).
    pub wall_m: f64,
    /// Longest length sold (m): the tank is cut from one piece.
    pub max_length_m: f64,
    /// Price per metre of tube (USD).
    pub price_usd_per_m: Option<f64>,
    /// Designation, vendor, part number and source of the entry.
    #[serde(flatten)]
    pub listing: Listing,
}

/// What every part's entry says besides its size: its name, where to buy it, where its size
/// comes from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Listing {
    /// Trade designation or series, e.g. "NPS 4 Sch 40", "ISO 15552" (may be empty).
    pub designation: String,
    /// Vendor (may be empty or an example such as "e.g. McMaster-Carr").
    pub vendor: String,
    /// Vendor part number; empty when not known for certain.
    pub part_number: String,
    /// Whether the price is an estimate rather than a quoted price.
    pub price_is_estimate: bool,
    /// Where the size comes from: a standard, or "vendor catalogue (estimate)".
    pub source: String,
    /// Free text.
    pub note: String,
    /// Line of the entry in its file.
    pub line: usize,
}

impl Tube {
    /// Outer radius r_o (m).
    pub fn outer_radius_m(&self) -> f64 {
        0.5 * self.outer_diameter_m
    }

    /// Real inner radius r_i = r_o - wall (m).
    pub fn inner_radius_m(&self) -> f64 {
        0.5 * self.outer_diameter_m - self.wall_m
    }

    /// "NPS 4 Sch 40 (pvc), OD 114.3 mm x wall 6.02 mm".
    pub fn describe(&self) -> String {
        let size = format!(
            "OD {} mm x wall {} mm",
            mm(self.outer_diameter_m),
            mm(self.wall_m)
        );
        if self.listing.designation.is_empty() {
            format!("{} tube, {size}", self.material)
        } else {
            format!("{} ({}), {size}", self.listing.designation, self.material)
        }
    }
}

/// A pneumatic cylinder: the piston.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cylinder {
    /// Bore (m): the piston diameter 2 r_p.
    pub bore_m: f64,
    /// Stroke L_r (m).
    pub stroke_m: f64,
    /// Retracted length minus stroke (m), when known: the cylinder is `stroke + dead` long.
    pub dead_length_m: Option<f64>,
    /// Width of the body's square profile (m), when known (else the bore is used).
    pub body_width_m: Option<f64>,
    /// Mass (kg), when known (else the model's rule rho_p pi r_p^2 L_p).
    pub mass_kg: Option<f64>,
    /// Price of one cylinder (USD), when known.
    pub price_usd: Option<f64>,
    /// Designation, vendor, part number and source of the entry.
    #[serde(flatten)]
    pub listing: Listing,
}

impl Cylinder {
    /// Piston radius r_p = bore / 2 (m).
    pub fn piston_radius_m(&self) -> f64 {
        0.5 * self.bore_m
    }

    /// The cylinder's retracted length L_p (m): stroke plus dead length, or the model's rule
    /// `ratio x stroke` when the dead length is not known.
    pub fn length_m(&self, piston_length_ratio: f64) -> f64 {
        match self.dead_length_m {
            Some(dead) => self.stroke_m + dead,
            None => piston_length_ratio * self.stroke_m,
        }
    }

    /// "ISO 15552 bore 40 mm x stroke 200 mm".
    pub fn describe(&self) -> String {
        let size = format!(
            "bore {} mm x stroke {} mm",
            mm(self.bore_m),
            mm(self.stroke_m)
        );
        if self.listing.designation.is_empty() {
            size
        } else {
            format!("{} {size}", self.listing.designation)
        }
    }
}

/// Tooth size of a pinion or rack.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ToothSize {
    /// Metric module m (mm): pitch diameter = m z.
    ModuleMm(f64),
    /// Diametral pitch P (teeth per inch of pitch diameter): pitch diameter = z / P inches.
    DiametralPitch(f64),
}

impl ToothSize {
    /// Pitch radius of a gear with `teeth` teeth (m).
    pub fn pitch_radius_m(self, teeth: u32) -> f64 {
        match self {
            ToothSize::ModuleMm(m) => 0.5e-3 * m * f64::from(teeth),
            ToothSize::DiametralPitch(dp) => 0.5 * f64::from(teeth) / dp * INCH_M,
        }
    }

    /// Whether a pinion and a rack of these sizes mesh.
    pub fn meshes_with(self, other: ToothSize) -> bool {
        let same = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs());
        match (self, other) {
            (ToothSize::ModuleMm(a), ToothSize::ModuleMm(b)) => same(a, b),
            (ToothSize::DiametralPitch(a), ToothSize::DiametralPitch(b)) => same(a, b),
            _ => false,
        }
    }
}

impl fmt::Display for ToothSize {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ToothSize::ModuleMm(m) => write!(f, "module {m}"),
            ToothSize::DiametralPitch(dp) => write!(f, "{dp} DP"),
        }
    }
}

/// A pinion: the gear on the driven axle.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Pinion {
    /// Module or diametral pitch; must match the rack's to mesh.
    pub tooth_size: ToothSize,
    /// Number of teeth z; with the tooth size it sets the pitch radius r_g.
    pub teeth: u32,
    /// Pressure angle (deg); must match the rack's to mesh.
    pub pressure_angle_deg: f64,
    /// Price of one pinion (USD), when known.
    pub price_usd: Option<f64>,
    /// Designation, vendor, part number and source of the entry.
    #[serde(flatten)]
    pub listing: Listing,
}

impl Pinion {
    /// Pitch radius r_g (m), from the tooth size and the number of teeth.
    pub fn pitch_radius_m(&self) -> f64 {
        self.tooth_size.pitch_radius_m(self.teeth)
    }

    /// "module 0.5, 20 teeth (pitch radius 5 mm)".
    pub fn describe(&self) -> String {
        format!(
            "{}, {} teeth, {} deg (pitch radius {} mm)",
            self.tooth_size,
            self.teeth,
            self.pressure_angle_deg,
            mm(self.pitch_radius_m())
        )
    }
}

/// A rack: it rides on the piston rod and turns the pinion.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rack {
    /// Module or diametral pitch; must match the pinion's to mesh.
    pub tooth_size: ToothSize,
    /// Pressure angle (deg); must match the pinion's to mesh.
    pub pressure_angle_deg: f64,
    /// Longest length sold (m): the rack is cut to the stroke.
    pub length_m: f64,
    /// Price of the length sold (USD), when known.
    pub price_usd: Option<f64>,
    /// Designation, vendor, part number and source of the entry.
    #[serde(flatten)]
    pub listing: Listing,
}

impl Rack {
    /// Whether this rack meshes with `pinion` (same tooth size and pressure angle).
    pub fn meshes_with(&self, pinion: &Pinion) -> bool {
        self.tooth_size.meshes_with(pinion.tooth_size)
            && (self.pressure_angle_deg - pinion.pressure_angle_deg).abs() < 1e-9
    }

    /// "module 0.5, 20 deg, sold 500 mm long".
    pub fn describe(&self) -> String {
        format!(
            "{}, {} deg, sold {} mm long",
            self.tooth_size,
            self.pressure_angle_deg,
            mm(self.length_m)
        )
    }
}

/// Every part the realistic-train search may use.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Catalogue {
    /// Where it was read from (a path, or `EMBEDDED_NAME`).
    pub origin: String,
    /// Tubes that can become the tank.
    pub tubes: Vec<Tube>,
    /// Pneumatic cylinders that can become the piston.
    pub cylinders: Vec<Cylinder>,
    /// Pinions for the driven axle.
    pub pinions: Vec<Pinion>,
    /// Racks for the piston rod.
    pub racks: Vec<Rack>,
}

impl Catalogue {
    /// The catalogue shipped in the binary (`data/catalogue.toml`).
    ///
    /// ```
    /// let cat = trainsweep::parts::Catalogue::embedded();
    /// assert!(cat.tubes.len() > 50 && !cat.cylinders.is_empty());
    /// assert!(cat.tubes.iter().all(|t| !t.listing.source.is_empty()));
    /// ```
    pub fn embedded() -> Catalogue {
        Catalogue::from_toml(Path::new(EMBEDDED_NAME), EMBEDDED_TOML)
            .expect("the embedded catalogue parses (checked by the tests)")
    }

    /// Reads a catalogue file: CSV when its name ends in `.csv`, TOML otherwise.
    pub fn from_file(path: &Path) -> Result<Catalogue> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let is_csv = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
        if is_csv {
            Catalogue::from_csv(path, &text)
        } else {
            Catalogue::from_toml(path, &text)
        }
    }

    /// Parses catalogue TOML; `path` is only used in messages.
    pub fn from_toml(path: &Path, text: &str) -> Result<Catalogue> {
        let records = toml_records(path, text)?;
        Catalogue::from_records(path, &records)
    }

    /// Parses catalogue CSV; `path` is only used in messages.
    ///
    /// ```
    /// use std::path::Path;
    /// use trainsweep::parts::Catalogue;
    /// let csv = "kind,module_mm,teeth,source\npinion,0.5,20;24,ISO 54\npinion,1,x,ISO 54\n";
    /// let err = Catalogue::from_csv(Path::new("c.csv"), csv).unwrap_err();
    /// assert!(err.to_string().starts_with("c.csv:3:10: pinion.teeth = x: not a number; give"));
    /// ```
    pub fn from_csv(path: &Path, text: &str) -> Result<Catalogue> {
        let records = csv_records(path, text)?;
        Catalogue::from_records(path, &records)
    }

    fn from_records(path: &Path, records: &[Record]) -> Result<Catalogue> {
        let mut cat = Catalogue {
            origin: path.display().to_string(),
            tubes: Vec::new(),
            cylinders: Vec::new(),
            pinions: Vec::new(),
            racks: Vec::new(),
        };
        for rec in records {
            let e = Entry { path, rec };
            e.check_keys()?;
            match rec.kind {
                Kind::Tube => cat.tubes.push(e.tube()?),
                Kind::Cylinder => cat.cylinders.extend(e.cylinders()?),
                Kind::Pinion => cat.pinions.extend(e.pinions()?),
                Kind::Rack => cat.racks.push(e.rack()?),
            }
        }
        Ok(cat)
    }

    /// How many tubes, cylinders, pinions and racks it holds ([`KINDS`]).
    pub(crate) fn sizes(&self) -> [usize; 4] {
        let (t, c) = (self.tubes.len(), self.cylinders.len());
        [t, c, self.pinions.len(), self.racks.len()]
    }

    /// Total number of parts.
    pub fn len(&self) -> usize {
        self.sizes().iter().sum()
    }

    /// Whether the catalogue holds no part at all.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// "120 tubes, 155 cylinders, 92 pinions, 20 racks".
    pub fn counts(&self) -> String {
        counts(self.sizes())
    }

    /// Each distinct source with the number of parts citing it, in first-seen order.
    pub fn sources(&self) -> Vec<(String, usize)> {
        let mut out: Vec<(String, usize)> = Vec::new();
        let all = self
            .tubes
            .iter()
            .map(|t| &t.listing.source)
            .chain(self.cylinders.iter().map(|c| &c.listing.source))
            .chain(self.pinions.iter().map(|p| &p.listing.source))
            .chain(self.racks.iter().map(|r| &r.listing.source));
        for s in all {
            match out.iter_mut().find(|(name, _)| name == s) {
                Some((_, n)) => *n += 1,
                None => out.push((s.clone(), 1)),
            }
        }
        out
    }
}

/// The kinds of part as counts name them, in the order of [`Catalogue::sizes`].
pub(crate) const KINDS: [&str; 4] = ["tubes", "cylinders", "pinions", "racks"];

/// "120 tubes, 155 cylinders, 92 pinions, 20 racks" of [`Catalogue::sizes`].
pub(crate) fn counts(sizes: [usize; 4]) -> String {
    let each: Vec<String> = KINDS
        .iter()
        .zip(sizes)
        .map(|(k, n)| format!("{n} {k}"))
        .collect();
    each.join(", ")
}

/// A length in millimetres with up to 3 decimals, trailing zeros dropped.
pub(crate) fn mm(v_m: f64) -> String {
    let s = format!("{:.3}", v_m * 1e3);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

// ---------------------------------------------------------------------------------------------
// Records: one entry of either format, with positions, before validation.

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Tube,
    Cylinder,
    Pinion,
    Rack,
}

impl Kind {
    const NAMES: &'static str = "tube, cylinder, pinion, rack";
    const ALL: [(Kind, &'static str); 4] = [
        (Kind::Tube, "tube"),
        (Kind::Cylinder, "cylinder"),
        (Kind::Pinion, "pinion"),
        (Kind::Rack, "rack"),
    ];

    fn parse(s: &str) -> Option<Kind> {
        Kind::ALL.iter().find(|(_, n)| *n == s).map(|(k, _)| *k)
    }

    fn name(self) -> &'static str {
        Kind::ALL[self as usize].1 // `ALL` is in declaration order
    }

    /// The fields an entry of this kind takes, in the order messages list them: the
    /// designation, the kind's own fields, then the listing's with the kind's price.
    fn allowed(self) -> Vec<&'static str> {
        let (own, price) = match self {
            Kind::Tube => (
                "material outer_diameter_mm outer_diameter_in wall_mm wall_in max_length_m \
                 max_length_ft",
                "price_usd_per_m",
            ),
            Kind::Cylinder => (
                "bore_mm stroke_mm strokes_mm dead_length_mm body_width_mm mass_kg",
                "price_usd",
            ),
            Kind::Pinion => (
                "module_mm diametral_pitch teeth pressure_angle_deg",
                "price_usd",
            ),
            Kind::Rack => (
                "module_mm diametral_pitch pressure_angle_deg length_mm length_in",
                "price_usd",
            ),
        };
        let listing = [
            "vendor",
            "part_number",
            price,
            "price_is_estimate",
            "source",
            "note",
        ];
        let own = own.split_whitespace();
        std::iter::once("designation")
            .chain(own)
            .chain(listing)
            .collect()
    }
}

/// A field's value as written.
#[derive(Debug, Clone, PartialEq)]
enum Val {
    /// A CSV cell: typed by the field that reads it.
    Text(String),
    /// A TOML string.
    Str(String),
    Num(f64),
    Bool(bool),
    List(Vec<Val>),
    /// A TOML value of a type no field takes (table, datetime).
    Other(&'static str),
}

impl fmt::Display for Val {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Val::Text(s) => f.write_str(s),
            Val::Str(s) => write!(f, "{s:?}"),
            Val::Num(v) => write!(f, "{v}"),
            Val::Bool(b) => write!(f, "{b}"),
            Val::List(items) => {
                let items: Vec<String> = items.iter().map(Val::to_string).collect();
                write!(f, "[{}]", items.join(", "))
            }
            Val::Other(what) => write!(f, "<{what}>"),
        }
    }
}

#[derive(Debug, Clone)]
struct Field {
    key: String,
    val: Val,
    line: usize,
    col: usize,
}

#[derive(Debug, Clone)]
struct Record {
    kind: Kind,
    line: usize,
    col: usize,
    fields: Vec<Field>,
}

fn toml_error(path: &Path, (line, column): (usize, usize), message: String) -> Error {
    Error::Toml {
        path: PathBuf::from(path),
        line,
        column,
        message,
    }
}

fn toml_records(path: &Path, text: &str) -> Result<Vec<Record>> {
    use toml::de::{DeTable, DeValue};

    fn convert(v: &DeValue<'_>) -> Val {
        match v {
            DeValue::String(s) => Val::Str(s.to_string()),
            DeValue::Integer(i) => {
                let digits: String = i.as_str().chars().filter(|c| *c != '_').collect();
                match i64::from_str_radix(&digits, i.radix()) {
                    Ok(n) => Val::Num(n as f64),
                    Err(_) => Val::Other("integer out of range"),
                }
            }
            DeValue::Float(x) => {
                let digits: String = x.as_str().chars().filter(|c| *c != '_').collect();
                match digits.parse::<f64>() {
                    Ok(v) => Val::Num(v),
                    Err(_) => Val::Other("float"),
                }
            }
            DeValue::Boolean(b) => Val::Bool(*b),
            DeValue::Datetime(_) => Val::Other("datetime"),
            DeValue::Array(items) => {
                Val::List(items.iter().map(|e| convert(e.get_ref())).collect())
            }
            DeValue::Table(_) => Val::Other("table"),
        }
    }

    let doc = DeTable::parse(text).map_err(|e| Error::toml(path, text, &e))?;
    let mut out = Vec::new();
    for (key, value) in doc.get_ref() {
        let at = line_col(text, key.span().start);
        let name: &str = key.get_ref();
        let Some(kind) = Kind::parse(name) else {
            let hint = match name.strip_suffix('s').and_then(Kind::parse) {
                Some(k) => format!(" (did you mean [[{}]]?)", k.name()),
                None => String::new(),
            };
            return Err(toml_error(
                path,
                at,
                format!(
                    "unknown table `{name}`{hint}; a catalogue holds arrays of tables named {}",
                    Kind::NAMES
                ),
            ));
        };
        let DeValue::Array(items) = value.get_ref() else {
            return Err(toml_error(
                path,
                at,
                format!("`{name}` must be an array of tables: write each part as [[{name}]]"),
            ));
        };
        for item in items.iter() {
            let (line, col) = line_col(text, item.span().start);
            let DeValue::Table(table) = item.get_ref() else {
                return Err(toml_error(
                    path,
                    (line, col),
                    format!("each `{name}` entry must be a table: write it as [[{name}]]"),
                ));
            };
            let mut fields: Vec<Field> = table
                .iter()
                .map(|(k, v)| {
                    let (line, col) = line_col(text, v.span().start);
                    Field {
                        key: k.get_ref().to_string(),
                        val: convert(v.get_ref()),
                        line,
                        col,
                    }
                })
                .collect();
            fields.sort_by_key(|f| (f.line, f.col));
            out.push(Record {
                kind,
                line,
                col,
                fields,
            });
        }
    }
    out.sort_by_key(|r| (r.line, r.col));
    Ok(out)
}

/// One CSV cell: its text (quotes removed) and where it starts (1-based line and column in
/// characters; a quoted cell starts at its opening quote).
struct Cell {
    text: String,
    line: usize,
    col: usize,
}

/// The rows of a CSV text, read with the `csv` crate (a quoted cell may hold commas, `""` and
/// newlines); blank rows and `#` comment lines are skipped. The crate gives each row's offset,
/// and each cell's is the previous one's plus the length the cell is written with.
fn csv_rows(path: &Path, text: &str) -> Result<Vec<Vec<Cell>>> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let bytes = text.as_bytes();
    let mut rows = Vec::new();
    let mut record = csv::StringRecord::new();
    loop {
        let read = reader.read_record(&mut record).map_err(|e| {
            let offset = e.position().map_or(text.len(), |p| p.byte() as usize);
            let (line, col) = char_line_col(text, offset);
            toml_error(path, (line, col), format!("not readable as CSV: {e}"))
        })?;
        if !read {
            break;
        }
        // The reader's position is before the blank and comment lines it skipped.
        let mut at = record.position().map_or(0, |p| p.byte() as usize);
        loop {
            match bytes.get(at) {
                Some(b'\r' | b'\n') => at += 1,
                Some(b'#') => at = text[at..].find('\n').map_or(text.len(), |n| at + n + 1),
                _ => break,
            }
        }
        let mut cells = Vec::with_capacity(record.len());
        for (i, cell) in record.iter().enumerate() {
            if i > 0 {
                at += 1; // the comma
            }
            let (line, col) = char_line_col(text, at);
            if bytes.get(at) == Some(&b'"') {
                let quoted = format!("\"{}\"", cell.replace('"', "\"\""));
                let closed = text[at..].starts_with(&quoted)
                    && !matches!(bytes.get(at + quoted.len()), Some(c) if !b",\r\n".contains(c));
                if !closed {
                    // The reader ends an unclosed quote at the end of the text.
                    let reason = if text[at..] == quoted[..quoted.len() - 1] {
                        "unterminated quote; close the cell with \""
                    } else {
                        "text after the closing quote; put the whole cell inside the quotes"
                    };
                    return Err(toml_error(path, (line, col), reason.into()));
                }
                at += quoted.len();
            } else {
                at += cell.len();
            }
            cells.push(Cell {
                text: cell.to_string(),
                line,
                col,
            });
        }
        let comment = cells
            .first()
            .is_some_and(|c| c.text.trim_start().starts_with('#'));
        let blank = cells.len() == 1 && cells[0].text.trim().is_empty();
        if !comment && !blank {
            rows.push(cells);
        }
    }
    Ok(rows)
}

/// The 1-based line and column (in characters) of byte `offset` of `text`.
fn char_line_col(text: &str, offset: usize) -> (usize, usize) {
    let (line, _) = line_col(text, offset);
    let start = text[..offset].rfind('\n').map_or(0, |nl| nl + 1);
    (line, text[start..offset].chars().count() + 1)
}

fn csv_records(path: &Path, text: &str) -> Result<Vec<Record>> {
    let mut rows = csv_rows(path, text)?.into_iter();
    let Some(header) = rows.next() else {
        return Ok(Vec::new());
    };
    let names = csv_header(path, &header)?;
    rows.map(|cells| csv_record(path, &names, &cells)).collect()
}

/// The column names of the header row: none empty, none twice, one of them `kind`.
fn csv_header(path: &Path, cells: &[Cell]) -> Result<Vec<String>> {
    let names: Vec<String> = cells.iter().map(|c| c.text.trim().to_string()).collect();
    for (j, (name, cell)) in names.iter().zip(cells).enumerate() {
        if name.is_empty() {
            return Err(toml_error(
                path,
                (cell.line, cell.col),
                "empty column name in the header".into(),
            ));
        }
        if names[..j].contains(name) {
            return Err(toml_error(
                path,
                (cell.line, cell.col),
                format!("column `{name}` appears twice in the header"),
            ));
        }
    }
    if !names.iter().any(|n| n == "kind") {
        return Err(toml_error(
            path,
            (cells[0].line, 1),
            format!(
                "the header has no `kind` column; the first line must name the columns, one of \
                 them `kind` ({})",
                Kind::NAMES
            ),
        ));
    }
    Ok(names)
}

/// One part row: its kind and its non-empty cells as fields of the header's names.
fn csv_record(path: &Path, names: &[String], cells: &[Cell]) -> Result<Record> {
    let line = cells[0].line;
    if let Some(extra) = cells.get(names.len()) {
        return Err(toml_error(
            path,
            (extra.line, extra.col),
            format!(
                "{} cells but the header names {} columns; quote cells that contain commas",
                cells.len(),
                names.len()
            ),
        ));
    }
    let mut kind = None;
    let mut fields = Vec::new();
    for (cell, name) in cells.iter().zip(names) {
        let value = cell.text.trim();
        if value.is_empty() {
            continue;
        }
        if name == "kind" {
            kind = Some(Kind::parse(value).ok_or_else(|| {
                toml_error(
                    path,
                    (cell.line, cell.col),
                    format!(
                        "kind = {value}: not a part kind; use one of {}",
                        Kind::NAMES
                    ),
                )
            })?);
        } else {
            fields.push(Field {
                key: name.clone(),
                val: Val::Text(value.to_string()),
                line: cell.line,
                col: cell.col,
            });
        }
    }
    let kind = kind.ok_or_else(|| {
        toml_error(
            path,
            (line, 1),
            format!("the `kind` cell is empty; use one of {}", Kind::NAMES),
        )
    })?;
    Ok(Record {
        kind,
        line,
        col: 1,
        fields,
    })
}

// ---------------------------------------------------------------------------------------------
// Validation: one record into typed parts.

struct Entry<'a> {
    path: &'a Path,
    rec: &'a Record,
}

impl Entry<'_> {
    fn kind(&self) -> &'static str {
        self.rec.kind.name()
    }

    fn at(&self, f: &Field, message: String) -> Error {
        toml_error(self.path, (f.line, f.col), message)
    }

    fn bad(&self, f: &Field, reason: &str) -> Error {
        self.at(
            f,
            format!("{}.{} = {}: {reason}", self.kind(), f.key, f.val),
        )
    }

    fn missing(&self, what: &str, hint: &str) -> Error {
        toml_error(
            self.path,
            (self.rec.line, self.rec.col),
            format!("{} entry is missing {what}{hint}", self.kind()),
        )
    }

    fn field(&self, key: &str) -> Option<&Field> {
        self.rec.fields.iter().find(|f| f.key == key)
    }

    /// [`Entry::at`] the field `key`, which the entry gives.
    fn at_key(&self, key: &str, message: String) -> Error {
        self.at(self.field(key).expect("given"), message)
    }

    fn check_keys(&self) -> Result<()> {
        let allowed = self.rec.kind.allowed();
        for f in &self.rec.fields {
            if !allowed.contains(&f.key.as_str()) {
                return Err(self.at(
                    f,
                    format!(
                        "unknown field `{}` in a {} entry; expected one of: {}",
                        f.key,
                        self.kind(),
                        allowed.join(", ")
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The field `key` read by `read`; `None` when the entry does not give it.
    fn read<T>(&self, key: &str, read: impl FnOnce(&Field) -> Result<T>) -> Result<Option<T>> {
        self.field(key).map(read).transpose()
    }

    fn text(&self, key: &str) -> Result<Option<String>> {
        self.read(key, |f| match &f.val {
            Val::Text(s) | Val::Str(s) => Ok(s.trim().to_string()),
            _ => Err(self.bad(f, "must be a string; put it in quotes")),
        })
    }

    fn flag(&self, key: &str) -> Result<Option<bool>> {
        self.read(key, |f| match &f.val {
            Val::Bool(b) => Ok(*b),
            Val::Text(s) => match s.to_ascii_lowercase().as_str() {
                "true" | "yes" => Ok(true),
                "false" | "no" => Ok(false),
                _ => Err(self.bad(f, "must be true or false")),
            },
            _ => Err(self.bad(f, "must be true or false")),
        })
    }

    fn number_of(&self, f: &Field, v: &Val) -> Result<f64> {
        let x = match v {
            Val::Num(x) => *x,
            Val::Text(s) => s
                .trim()
                .parse::<f64>()
                .map_err(|_| self.bad(f, &format!("not a number; {}", number_hint(&f.key))))?,
            Val::Str(_) => {
                return Err(self.bad(f, "must be a number, not a string; drop the quotes"))
            }
            _ => return Err(self.bad(f, "must be a number")),
        };
        if x.is_finite() && x > 0.0 {
            Ok(x)
        } else {
            Err(self.bad(f, "must be a finite number greater than 0"))
        }
    }

    fn number(&self, key: &str) -> Result<Option<f64>> {
        self.read(key, |f| self.number_of(f, &f.val))
    }

    /// A list of numbers: a TOML array, a CSV cell with `;` between values, or one number.
    fn numbers(&self, key: &str) -> Result<Option<Vec<f64>>> {
        self.read(key, |f| {
            let items: Vec<Val> = match &f.val {
                Val::List(items) => items.clone(),
                Val::Text(s) => s
                    .split(';')
                    .map(|p| Val::Text(p.trim().to_string()))
                    .collect(),
                other => vec![other.clone()],
            };
            if items.is_empty() {
                return Err(self.bad(f, "the list is empty; give at least one value"));
            }
            items.iter().map(|v| self.number_of(f, v)).collect()
        })
    }

    /// One of several spellings of a required quantity (`wall_mm` or `wall_in`), in SI.
    fn required(&self, keys: &[(&str, f64)], what: &str) -> Result<f64> {
        let given: Vec<&(&str, f64)> = keys
            .iter()
            .filter(|(k, _)| self.field(k).is_some())
            .collect();
        match given.as_slice() {
            [] => {
                let all: Vec<&str> = keys.iter().map(|(k, _)| *k).collect();
                Err(self.missing(&format!("{what} (`{}`)", all.join("` or `")), ""))
            }
            [(key, factor)] => Ok(self.number(key)?.expect("given") * factor),
            [_, (second, _), ..] => {
                let both: Vec<&str> = given.iter().map(|(k, _)| *k).collect();
                let kind = self.kind();
                let message = format!(
                    "{kind} gives {what} twice ({}); keep one",
                    both.join(" and ")
                );
                Err(self.at_key(second, message))
            }
        }
    }

    fn listing(&self) -> Result<Listing> {
        let source = self
            .text("source")?
            .filter(|s| !s.is_empty())
            .ok_or_else(|| {
                self.missing(
                "`source`",
                "; name the standard the size comes from, or write \"vendor catalogue (estimate)\"",
            )
            })?;
        Ok(Listing {
            designation: self.text("designation")?.unwrap_or_default(),
            vendor: self.text("vendor")?.unwrap_or_default(),
            part_number: self.text("part_number")?.unwrap_or_default(),
            price_is_estimate: self.flag("price_is_estimate")?.unwrap_or(true),
            source,
            note: self.text("note")?.unwrap_or_default(),
            line: self.rec.line,
        })
    }

    /// Refuses a part number on an entry that expands into several parts.
    fn single_part_number(&self, c: &Listing, list_key: &str, n: usize) -> Result<()> {
        if n > 1 && !c.part_number.is_empty() {
            return Err(self.at_key(
                "part_number",
                format!(
                    "{}.part_number: a part number names one part, but `{list_key}` lists {n}; \
                     give it on an entry with a single value",
                    self.kind()
                ),
            ));
        }
        Ok(())
    }

    fn tooth_size(&self) -> Result<ToothSize> {
        match (self.number("module_mm")?, self.number("diametral_pitch")?) {
            (Some(m), None) => Ok(ToothSize::ModuleMm(m)),
            (None, Some(dp)) => Ok(ToothSize::DiametralPitch(dp)),
            (Some(_), Some(_)) => Err(self.at_key(
                "diametral_pitch",
                format!(
                    "{} gives both module_mm and diametral_pitch; a gear has one tooth size",
                    self.kind()
                ),
            )),
            (None, None) => {
                Err(self.missing("its tooth size (`module_mm` or `diametral_pitch`)", ""))
            }
        }
    }

    fn pressure_angle(&self) -> Result<f64> {
        let pa = self.number("pressure_angle_deg")?.unwrap_or(20.0);
        if pa >= 45.0 {
            let f = self.field("pressure_angle_deg").expect("given");
            return Err(self.bad(f, "must be below 45 degrees (usual values: 14.5, 20, 25)"));
        }
        Ok(pa)
    }

    fn tube(&self) -> Result<Tube> {
        let material = match self.text("material")? {
            Some(name) => name
                .parse::<Material>()
                .map_err(|e| self.at_key("material", format!("{}.material: {e}", self.kind())))?,
            None => return Err(self.missing("`material`", &format!(" (one of: {})", materials()))),
        };
        let od = self.required(
            &[("outer_diameter_mm", 1e-3), ("outer_diameter_in", INCH_M)],
            "the outer diameter",
        )?;
        let wall = self.required(
            &[("wall_mm", 1e-3), ("wall_in", INCH_M)],
            "the wall thickness",
        )?;
        if wall >= 0.5 * od {
            let f = self
                .field("wall_mm")
                .or_else(|| self.field("wall_in"))
                .expect("given");
            return Err(self.bad(
                f,
                &format!(
                    "the wall must be thinner than half the outer diameter ({} mm)",
                    mm(0.5 * od)
                ),
            ));
        }
        let lengths = [("max_length_m", 1.0), ("max_length_ft", FOOT_M)];
        Ok(Tube {
            material,
            outer_diameter_m: od,
            wall_m: wall,
            max_length_m: self.required(&lengths, "the longest length sold")?,
            price_usd_per_m: self.number("price_usd_per_m")?,
            listing: self.listing()?,
        })
    }

    fn cylinders(&self) -> Result<Vec<Cylinder>> {
        let bore = self
            .number("bore_mm")?
            .ok_or_else(|| self.missing("`bore_mm`", ""))?
            * 1e-3;
        let strokes = match (self.number("stroke_mm")?, self.numbers("strokes_mm")?) {
            (Some(s), None) => vec![s],
            (None, Some(list)) => list,
            (Some(_), Some(_)) => {
                return Err(self.at_key(
                    "strokes_mm",
                    "cylinder gives both stroke_mm and strokes_mm; keep one".into(),
                ));
            }
            (None, None) => {
                return Err(self.missing("its stroke (`stroke_mm`, or a list `strokes_mm`)", ""))
            }
        };
        let dead = self.number("dead_length_mm")?.map(|v| v * 1e-3);
        let body = self.number("body_width_mm")?.map(|v| v * 1e-3);
        let mass = self.number("mass_kg")?;
        let price = self.number("price_usd")?;
        let c = self.listing()?;
        self.single_part_number(&c, "strokes_mm", strokes.len())?;
        if strokes.len() > 1 && mass.is_some() {
            return Err(self.at_key(
                "mass_kg",
                "cylinder.mass_kg: one mass cannot fit several strokes; give each stroke its own \
                 entry with its mass"
                    .into(),
            ));
        }
        Ok(strokes
            .into_iter()
            .map(|s| Cylinder {
                bore_m: bore,
                stroke_m: s * 1e-3,
                dead_length_m: dead,
                body_width_m: body,
                mass_kg: mass,
                price_usd: price,
                listing: c.clone(),
            })
            .collect())
    }

    fn pinions(&self) -> Result<Vec<Pinion>> {
        let size = self.tooth_size()?;
        let teeth_f = self.field("teeth");
        let teeth = self
            .numbers("teeth")?
            .ok_or_else(|| self.missing("`teeth` (a number or a list)", ""))?;
        let teeth = teeth
            .into_iter()
            .map(|z| {
                if z.fract() == 0.0 && (4.0..=10_000.0).contains(&z) {
                    Ok(z as u32)
                } else {
                    let f = teeth_f.expect("given");
                    Err(self.bad(f, "teeth must be whole numbers of at least 4"))
                }
            })
            .collect::<Result<Vec<u32>>>()?;
        let pa = self.pressure_angle()?;
        let price = self.number("price_usd")?;
        let c = self.listing()?;
        self.single_part_number(&c, "teeth", teeth.len())?;
        Ok(teeth
            .into_iter()
            .map(|z| Pinion {
                tooth_size: size,
                teeth: z,
                pressure_angle_deg: pa,
                price_usd: price,
                listing: c.clone(),
            })
            .collect())
    }

    fn rack(&self) -> Result<Rack> {
        let lengths = [("length_mm", 1e-3), ("length_in", INCH_M)];
        Ok(Rack {
            tooth_size: self.tooth_size()?,
            pressure_angle_deg: self.pressure_angle()?,
            length_m: self.required(&lengths, "its length")?,
            price_usd: self.number("price_usd")?,
            listing: self.listing()?,
        })
    }
}

fn materials() -> String {
    Material::ALL.map(|m| m.name()).join(", ")
}

/// What a numeric catalogue field takes, from its name's unit suffix.
fn number_hint(key: &str) -> String {
    let unit = [
        ("_usd_per_m", "USD per m"),
        ("_mm", "mm"),
        ("_in", "inches"),
        ("_ft", "feet"),
        ("_m", "m"),
        ("_kg", "kg"),
        ("_usd", "USD"),
        ("_deg", "degrees"),
    ]
    .iter()
    .find(|(s, _)| key.ends_with(s))
    .map(|(_, u)| *u);
    match unit {
        Some(u) => format!("give a number greater than 0, in {u}"),
        None => "give a number greater than 0".to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toml_err(text: &str) -> String {
        Catalogue::from_toml(Path::new("c.toml"), text)
            .unwrap_err()
            .to_string()
    }

    fn csv_err(text: &str) -> String {
        Catalogue::from_csv(Path::new("c.csv"), text)
            .unwrap_err()
            .to_string()
    }

    const TUBE: &str = "[[tube]]\nmaterial = \"pvc\"\nouter_diameter_in = 4.5\nwall_in = 0.237\n\
                        max_length_m = 6.1\nsource = \"ASTM D1785\"\n";

    #[test]
    fn the_embedded_catalogue_parses_and_every_part_names_its_source() {
        let cat = Catalogue::embedded();
        assert!(!cat.tubes.is_empty() && !cat.racks.is_empty());
        for m in Material::ALL {
            assert!(cat.tubes.iter().any(|t| t.material == m), "no {m} tube");
        }
        assert!(cat.sources().iter().all(|(s, _)| !s.is_empty()));
    }

    #[test]
    fn a_table_with_a_plural_name_suggests_the_singular() {
        let msg = toml_err(&TUBE.replace("[[tube]]", "[[tubes]]"));
        assert!(
            msg.starts_with("c.toml:1:3: unknown table `tubes` (did you mean [[tube]]?)"),
            "{msg}"
        );
    }

    #[test]
    fn a_length_given_twice_is_refused() {
        let msg = toml_err(&format!("{TUBE}wall_mm = 6\n"));
        assert!(
            msg.contains("tube gives the wall thickness twice (wall_mm and wall_in)"),
            "{msg}"
        );
    }

    #[test]
    fn a_wall_thicker_than_the_radius_is_refused() {
        let msg = toml_err(&TUBE.replace("wall_in = 0.237", "wall_in = 3"));
        assert_eq!(
            msg,
            "c.toml:4:11: tube.wall_in = 3: the wall must be thinner than half the outer \
             diameter (57.15 mm)"
        );
    }

    #[test]
    fn a_part_number_on_a_list_of_strokes_is_refused() {
        let msg = toml_err(
            "[[cylinder]]\nbore_mm = 40\nstrokes_mm = [100, 200]\npart_number = \"X\"\n\
             source = \"ISO 15552\"\n",
        );
        assert!(
            msg.starts_with("c.toml:4:15: cylinder.part_number: a part number names one part"),
            "{msg}"
        );
    }

    #[test]
    fn a_quoted_number_is_a_type_error_in_toml_but_fine_in_csv() {
        let msg = toml_err(&TUBE.replace("wall_in = 0.237", "wall_in = \"0.237\""));
        assert!(
            msg.contains("tube.wall_in = \"0.237\": must be a number, not a string"),
            "{msg}"
        );
        let csv = "kind,material,outer_diameter_in,wall_in,max_length_m,source\n\
                   tube,pvc,4.5,\"0.237\",6.1,\"ASTM D1785, Sch 40\"\n";
        let cat = Catalogue::from_csv(Path::new("c.csv"), csv).unwrap();
        assert_eq!(cat.tubes[0].listing.source, "ASTM D1785, Sch 40");
        assert!((cat.tubes[0].wall_m - 0.237 * INCH_M).abs() < 1e-15);
    }

    #[test]
    fn lists_expand_into_one_part_per_value() {
        let cat = Catalogue::from_toml(
            Path::new("c.toml"),
            "[[pinion]]\nmodule_mm = 0.5\nteeth = [12, 20]\nsource = \"ISO 54\"\n\
             [[rack]]\nmodule_mm = 0.5\nlength_mm = 500\nsource = \"ISO 54\"\n",
        )
        .unwrap();
        assert_eq!(cat.pinions.len(), 2);
        assert!((cat.pinions[1].pitch_radius_m() - 0.005).abs() < 1e-15);
        assert!(cat.racks[0].meshes_with(&cat.pinions[0]));
    }

    #[test]
    fn diametral_pitch_gives_the_pitch_radius_in_inches() {
        let r = ToothSize::DiametralPitch(32.0).pitch_radius_m(16);
        assert!((r - 0.25 * INCH_M).abs() < 1e-15);
        assert!(!ToothSize::DiametralPitch(32.0).meshes_with(ToothSize::ModuleMm(0.8)));
    }

    #[test]
    fn csv_cells_are_read_with_quotes_and_columns() {
        let good = "kind,designation,module_mm,teeth,source,note\n\
                    pinion,\"a \"\"b\"\"\",0.5,12,ISO 54,x\n";
        let rows = csv_rows(Path::new("c.csv"), good).unwrap();
        let at: Vec<_> = rows[1].iter().map(|c| (c.text.as_str(), c.col)).collect();
        let want = [("pinion", 1), ("a \"b\"", 8), ("0.5", 18), ("12", 22)];
        assert_eq!(at[..4], want);
        assert_eq!(at[4..], [("ISO 54", 25), ("x", 32)]);
        let msg = csv_err(&format!("{good}pinion,,0.5,12,ISO 54,\"y\n"));
        assert_eq!(
            msg,
            "c.csv:3:23: unterminated quote; close the cell with \""
        );
        let msg = csv_err(&format!("{good}pinion,,0.5,12,ISO 54,\"y\"z\n"));
        assert_eq!(
            msg,
            "c.csv:3:23: text after the closing quote; put the whole cell inside the quotes"
        );
    }

    #[test]
    fn a_quoted_csv_cell_may_hold_a_comma_and_a_newline() {
        let csv = "kind,designation,module_mm,teeth,source,note\r\n\
                   # a comment\r\n\
                   \r\n\
                   pinion,\"module 0.5,\nsteel\",0.5,12,ISO 54,\"two\r\nlines\"\r\n\
                   \x20 # an indented comment\n\
                   pinion,,0.5,x,ISO 54,\n";
        let msg = csv_err(csv);
        // The row after the two two-line cells and the comment is on line 8.
        assert!(
            msg.starts_with("c.csv:8:13: pinion.teeth = x: not a number"),
            "{msg}"
        );
        let cat = Catalogue::from_csv(Path::new("c.csv"), &csv.replace(",x,", ",16,")).unwrap();
        assert_eq!(cat.pinions.len(), 2);
        assert_eq!(cat.pinions[0].listing.designation, "module 0.5,\nsteel");
        assert_eq!(cat.pinions[0].listing.note, "two\r\nlines");
        assert_eq!(
            (cat.pinions[0].listing.line, cat.pinions[1].listing.line),
            (4, 8)
        );
        // A cell after the newline is placed on its own line.
        let msg = csv_err(&csv.replace(",12,", ",y,"));
        assert!(msg.starts_with("c.csv:5:12: pinion.teeth = y"), "{msg}");
    }
}
