//! The dataset's columns and how a slice of evaluations becomes one Arrow record batch.
//!
//! Arrays are built column by column straight from the evaluations: each numeric column is one
//! `Vec<f64>` handed to Arrow without a copy. The three text columns (`placement`, `status` and
//! the items of `violations`) are built as dictionary arrays over small fixed dictionaries, so
//! no row allocates a `String` and the Parquet encoder reuses its dictionary index for every
//! row instead of hashing the text again. The files carry no Arrow schema, so every reader sees
//! plain strings (`violations` is a list of strings).

use std::sync::{Arc, OnceLock};

use arrow_array::builder::{NullBufferBuilder, OffsetBufferBuilder};
use arrow_array::types::Int8Type;
use arrow_array::{
    ArrayRef, BooleanArray, DictionaryArray, Float64Array, Int64Array, Int8Array, ListArray,
    RecordBatch, StringArray, UInt64Array,
};
use arrow_schema::{DataType, Field, Schema, SchemaRef};

use crate::model::{Constraint, Placement, Var};
use crate::sim::{Evaluation, Status};

/// Statuses in dictionary order.
const STATUSES: [Status; 4] = [
    Status::Ok,
    Status::NoStart,
    Status::Stall,
    Status::StepLimit,
];

/// One column of the dataset: name, unit and meaning (for docs and `--help`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ColumnDoc {
    pub name: &'static str,
    pub unit: &'static str,
    pub meaning: &'static str,
}

/// Every column of a dataset file, in order. The partition column `material` is not in the
/// files: it comes from the directory name (`material=pvc`).
pub fn columns() -> Vec<ColumnDoc> {
    let c = |name, unit, meaning| ColumnDoc {
        name,
        unit,
        meaning,
    };
    let mut cols = vec![
        c(
            "sample_id",
            "-",
            "design point index j (the same j is the same point for every material and placement)",
        ),
        c("placement", "-", "piston placement: behind or underneath"),
    ];
    for var in Var::ALL {
        cols.push(c(var.name(), var.unit(), var.symbol()));
    }
    cols.extend([
        c("feasible", "-", "every constraint holds"),
        c("status", "-", "ok, no_start, stall or step_limit"),
        c("violations", "-", "names of every violated constraint"),
    ]);
    for con in Constraint::ALL {
        cols.push(c(con.column(), con.unit(), con.describe()));
    }
    cols.extend([
        c(
            "t_finish_s",
            "s",
            "time to the finish line (null when not reached)",
        ),
        c("x_stop_m", "m", "where the train comes to rest"),
        c("v_max_m_s", "m/s", "highest speed"),
        c(
            "t_thrust_end_s",
            "s",
            "end of the thrust stage (null when it never ends)",
        ),
        c("mass_kg", "kg", "total mass m"),
        c("tank_volume_m3", "m^3", "tank gas volume V0"),
        c("train_height_m", "m", "train height H"),
        c("train_length_m", "m", "train length on the set-up track"),
        c(
            "max_traction_n",
            "N",
            "largest traction over the thrust stage",
        ),
    ]);
    cols
}

fn dict_type() -> DataType {
    DataType::Dictionary(Box::new(DataType::Int8), Box::new(DataType::Utf8))
}

/// The Arrow schema of a dataset file.
pub fn schema() -> SchemaRef {
    schema_for(false)
}

/// The Arrow schema of a dataset file, with a `design_id` column (Int64, after `sample_id`)
/// when the sweep's design table has one.
pub fn schema_for(design_id: bool) -> SchemaRef {
    static PLAIN: OnceLock<SchemaRef> = OnceLock::new();
    static WITH_ID: OnceLock<SchemaRef> = OnceLock::new();
    let cell = if design_id { &WITH_ID } else { &PLAIN };
    cell.get_or_init(|| {
        let f64_col = |name: &str, nullable: bool| Field::new(name, DataType::Float64, nullable);
        let mut fields = vec![Field::new("sample_id", DataType::UInt64, false)];
        if design_id {
            fields.push(Field::new("design_id", DataType::Int64, false));
        }
        fields.push(Field::new("placement", dict_type(), false));
        fields.extend(Var::ALL.map(|v| f64_col(v.name(), false)));
        fields.extend([
            Field::new("feasible", DataType::Boolean, false),
            Field::new("status", dict_type(), false),
            Field::new(
                "violations",
                DataType::List(Arc::new(Field::new("element", dict_type(), false))),
                false,
            ),
        ]);
        fields.extend(Constraint::ALL.map(|c| f64_col(c.column(), false)));
        fields.extend([
            f64_col("t_finish_s", true),
            f64_col("x_stop_m", false),
            f64_col("v_max_m_s", false),
            f64_col("t_thrust_end_s", true),
            f64_col("mass_kg", false),
            f64_col("tank_volume_m3", false),
            f64_col("train_height_m", false),
            f64_col("train_length_m", false),
            f64_col("max_traction_n", false),
        ]);
        Arc::new(Schema::new(fields))
    })
    .clone()
}

/// The small dictionaries, built once.
struct Dictionaries {
    placement: ArrayRef,
    status: ArrayRef,
    constraint: ArrayRef,
    element: Arc<Field>,
}

fn dictionaries() -> &'static Dictionaries {
    static D: OnceLock<Dictionaries> = OnceLock::new();
    D.get_or_init(|| Dictionaries {
        placement: Arc::new(StringArray::from(Placement::ALL.map(|p| p.name()).to_vec())),
        status: Arc::new(StringArray::from(STATUSES.map(|s| s.name()).to_vec())),
        constraint: Arc::new(StringArray::from(
            Constraint::ALL.map(|c| c.name()).to_vec(),
        )),
        element: Arc::new(Field::new("element", dict_type(), false)),
    })
}

fn dict(keys: Vec<i8>, values: &ArrayRef) -> ArrayRef {
    Arc::new(DictionaryArray::<Int8Type>::new(
        Int8Array::from(keys),
        values.clone(),
    ))
}

/// Builds the record batch of `evals`; `sample_ids[i]` is the design point index of `evals[i]`.
///
/// ```
/// use trainsweep::{evaluate, Design, Params, SimOptions};
/// use trainsweep::store::{record_batch, schema};
/// let e = evaluate(&Params::default(), &Design::TABLE4, &SimOptions::default());
/// let batch = record_batch(&[e], &[7]);
/// assert_eq!(batch.num_rows(), 1);
/// assert_eq!(batch.schema(), schema());
/// ```
pub fn record_batch(evals: &[Evaluation], sample_ids: &[u64]) -> RecordBatch {
    record_batch_with(evals, sample_ids, None)
}

/// [`record_batch`] with a `design_id` column when `design_ids` is given (one per row), in the
/// schema of [`schema_for`]`(true)`.
pub fn record_batch_with(
    evals: &[Evaluation],
    sample_ids: &[u64],
    design_ids: Option<&[i64]>,
) -> RecordBatch {
    assert_eq!(
        evals.len(),
        sample_ids.len(),
        "one sample id per evaluation"
    );
    if let Some(ids) = design_ids {
        assert_eq!(ids.len(), evals.len(), "one design id per evaluation");
    }
    let mut rows = Rows::with_capacity(evals.len(), design_ids.is_some());
    for (i, (e, &j)) in evals.iter().zip(sample_ids).enumerate() {
        rows.push(e, j, design_ids.map(|ids| ids[i]));
    }
    rows.finish()
}

/// The float columns that are never null, in schema order (`t_finish_s` and `t_thrust_end_s`,
/// which may be, are kept apart).
const F64_COLUMNS: usize = 6 + Constraint::ALL.len() + 7;

/// Rows appended one evaluation at a time straight into their column buffers, then handed to
/// Arrow without a copy ([`Rows::finish`]). A sweep worker appends each row as it produces it,
/// while the evaluation is still in cache, so no evaluation is stored and no column is gathered
/// from an array of evaluations afterwards.
pub struct Rows {
    sample_id: Vec<u64>,
    design_id: Option<Vec<i64>>,
    placement: Vec<i8>,
    feasible: Vec<bool>,
    status: Vec<i8>,
    /// `violations`: the list offsets and the constraint keys of every list.
    offsets: OffsetBufferBuilder<i32>,
    items: Vec<i8>,
    floats: [Vec<f64>; F64_COLUMNS],
    t_finish: Vec<f64>,
    t_finish_valid: NullBufferBuilder,
    t_thrust_end: Vec<f64>,
    t_thrust_end_valid: NullBufferBuilder,
}

impl Rows {
    /// Room for `n` rows; `design_id`: the rows carry a `design_id` ([`schema_for`]`(true)`).
    pub fn with_capacity(n: usize, design_id: bool) -> Self {
        Rows {
            sample_id: Vec::with_capacity(n),
            design_id: design_id.then(|| Vec::with_capacity(n)),
            placement: Vec::with_capacity(n),
            feasible: Vec::with_capacity(n),
            status: Vec::with_capacity(n),
            offsets: OffsetBufferBuilder::new(n),
            items: Vec::with_capacity(n * 3),
            floats: std::array::from_fn(|_| Vec::with_capacity(n)),
            t_finish: Vec::with_capacity(n),
            t_finish_valid: NullBufferBuilder::new(n),
            t_thrust_end: Vec::with_capacity(n),
            t_thrust_end_valid: NullBufferBuilder::new(n),
        }
    }

    /// Rows so far.
    pub fn len(&self) -> usize {
        self.sample_id.len()
    }

    /// Whether no row was appended.
    pub fn is_empty(&self) -> bool {
        self.sample_id.is_empty()
    }

    /// Appends the row of `e`, design point `sample_id`, with its `design_id` when the rows
    /// carry one.
    ///
    /// # Panics
    /// When `design_id` is given for rows without the column, or missing for rows with it.
    pub fn push(&mut self, e: &Evaluation, sample_id: u64, design_id: Option<i64>) {
        self.sample_id.push(sample_id);
        match (&mut self.design_id, design_id) {
            (Some(ids), Some(id)) => ids.push(id),
            (None, None) => {}
            _ => panic!("a design_id for every row of a table with the column, none otherwise"),
        }
        self.placement.push(e.design.placement as i8);
        self.feasible.push(e.feasible());
        self.status.push(match e.outcome.status {
            Status::Ok => 0,
            Status::NoStart => 1,
            Status::Stall => 2,
            Status::StepLimit => 3,
        });
        let bits = e.violations.bits();
        self.offsets.push_length(bits.count_ones() as usize);
        let mut b = bits;
        while b != 0 {
            self.items.push(b.trailing_zeros() as i8);
            b &= b - 1;
        }
        let (d, m, o, r) = (&e.design, &e.margins, &e.outcome, &e.derived);
        let values: [f64; F64_COLUMNS] = [
            d.tank_length_m,
            d.tank_radius_m,
            d.p0_gauge_pa,
            d.gear_radius_m,
            d.stroke_m,
            d.piston_radius_m,
            m.height_m,
            m.width_m,
            m.length_m,
            m.gear_m,
            m.wheel_slip_n,
            m.finish_m,
            m.track_end_m,
            m.bounds,
            o.x_stop_m,
            o.v_max_m_s,
            r.mass_kg,
            r.tank_volume_m3,
            r.height_m,
            r.length_m,
            o.max_traction_n,
        ];
        for (col, v) in self.floats.iter_mut().zip(values) {
            col.push(v);
        }
        self.t_finish.push(o.t_finish_s.unwrap_or(0.0));
        self.t_finish_valid.append(o.t_finish_s.is_some());
        self.t_thrust_end.push(o.t_thrust_end_s.unwrap_or(0.0));
        self.t_thrust_end_valid.append(o.t_thrust_end_s.is_some());
    }

    /// The record batch of the rows, in [`schema_for`]'s column order.
    pub fn finish(self) -> RecordBatch {
        let d = dictionaries();
        let has_id = self.design_id.is_some();
        let mut cols: Vec<ArrayRef> = Vec::with_capacity(33);
        cols.push(Arc::new(UInt64Array::from(self.sample_id)));
        if let Some(ids) = self.design_id {
            cols.push(Arc::new(Int64Array::from(ids)));
        }
        cols.push(dict(self.placement, &d.placement));
        let mut floats = self
            .floats
            .into_iter()
            .map(|v| -> ArrayRef { Arc::new(Float64Array::from(v)) });
        cols.extend(floats.by_ref().take(6));
        cols.push(Arc::new(BooleanArray::from(self.feasible)));
        cols.push(dict(self.status, &d.status));
        let offsets = self.offsets;
        cols.push(Arc::new(ListArray::new(
            d.element.clone(),
            offsets.finish(),
            dict(self.items, &d.constraint),
            None,
        )));
        cols.extend(floats.by_ref().take(Constraint::ALL.len()));
        let mut t_finish_valid = self.t_finish_valid;
        let mut t_thrust_end_valid = self.t_thrust_end_valid;
        let nullable = |v: Vec<f64>, valid: &mut NullBufferBuilder| -> ArrayRef {
            Arc::new(Float64Array::new(v.into(), valid.finish()))
        };
        cols.push(nullable(self.t_finish, &mut t_finish_valid));
        cols.extend(floats.by_ref().take(2));
        cols.push(nullable(self.t_thrust_end, &mut t_thrust_end_valid));
        cols.extend(floats);
        RecordBatch::try_new(schema_for(has_id), cols).expect("the columns match the schema")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{evaluate, Design, Params, SimOptions};

    #[test]
    fn the_schema_and_the_column_docs_agree() {
        let names: Vec<String> = schema().fields().iter().map(|f| f.name().clone()).collect();
        let docs: Vec<&str> = columns().iter().map(|c| c.name).collect();
        assert_eq!(names, docs);
        assert!(!names.iter().any(|n| n == "material"));
    }

    #[test]
    fn violations_become_a_list_of_constraint_names() {
        let e = evaluate(&Params::default(), &Design::TABLE4, &SimOptions::default());
        let batch = record_batch(&[e, e], &[0, 1]);
        let list = batch
            .column_by_name("violations")
            .unwrap()
            .as_any()
            .downcast_ref::<ListArray>()
            .unwrap();
        let first = list.value(0);
        let items = first
            .as_any()
            .downcast_ref::<DictionaryArray<Int8Type>>()
            .unwrap();
        let dict = items
            .values()
            .as_any()
            .downcast_ref::<StringArray>()
            .unwrap();
        let names: Vec<&str> = items
            .keys()
            .iter()
            .map(|k| dict.value(k.unwrap() as usize))
            .collect();
        assert_eq!(names, ["height", "width", "wheel_slip"]);
    }
}
