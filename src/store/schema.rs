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

/// Rows gathered into the columns at a time: their evaluations (about 340 bytes each) stay in
/// the core's L2 cache while all 28 columns take their values, where one pass over a whole
/// batch per column read every evaluation's cache lines from L3 28 times.
const GATHER_ROWS: usize = 512;

/// An f64 column with nulls (`None`), from its values and validity.
fn nullable(values: Vec<f64>, mut valid: NullBufferBuilder) -> ArrayRef {
    let (_, values, _) = Float64Array::from(values).into_parts();
    Arc::new(Float64Array::new(values, valid.finish()))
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
    let d = dictionaries();
    let n = evals.len();
    // Every column at once, GATHER_ROWS rows at a time (see there). `float_columns!` lists the plain
    // f64 columns in schema order, each with the field it takes.
    macro_rules! float_columns {
        ($fl:ident, $gather:ident; $($name:ident: $e:ident => $get:expr),* $(,)?) => {
            struct Floats { $($name: Vec<f64>),* }
            let mut $fl = Floats { $($name: Vec::with_capacity(n)),* };
            let $gather = |fl: &mut Floats, block: &[Evaluation]| {
                $(fl.$name.extend(block.iter().map(|$e| $get));)*
            };
        };
    }
    float_columns! {
        fl, gather;
        tank_length: e => e.design.tank_length_m,
        tank_radius: e => e.design.tank_radius_m,
        p0_gauge: e => e.design.p0_gauge_pa,
        gear_radius: e => e.design.gear_radius_m,
        stroke: e => e.design.stroke_m,
        piston_radius: e => e.design.piston_radius_m,
        height_margin: e => e.margins.height_m,
        width_margin: e => e.margins.width_m,
        length_margin: e => e.margins.length_m,
        gear_margin: e => e.margins.gear_m,
        slip_margin: e => e.margins.wheel_slip_n,
        finish_margin: e => e.margins.finish_m,
        track_end_margin: e => e.margins.track_end_m,
        bounds_margin: e => e.margins.bounds,
        t_finish: e => e.outcome.t_finish_s.unwrap_or(0.0),
        x_stop: e => e.outcome.x_stop_m,
        v_max: e => e.outcome.v_max_m_s,
        t_thrust_end: e => e.outcome.t_thrust_end_s.unwrap_or(0.0),
        mass: e => e.derived.mass_kg,
        volume: e => e.derived.tank_volume_m3,
        height: e => e.derived.height_m,
        length: e => e.derived.length_m,
        max_traction: e => e.outcome.max_traction_n,
    }
    let mut placement: Vec<i8> = Vec::with_capacity(n);
    let mut feasible: Vec<bool> = Vec::with_capacity(n);
    let mut status: Vec<i8> = Vec::with_capacity(n);
    let mut finished = NullBufferBuilder::new(n);
    let mut thrust_ended = NullBufferBuilder::new(n);
    // violations: a list per row over the constraint dictionary
    let mut offsets = OffsetBufferBuilder::<i32>::new(n);
    let mut items: Vec<i8> = Vec::with_capacity(n * 3);
    for block in evals.chunks(GATHER_ROWS) {
        gather(&mut fl, block);
        placement.extend(block.iter().map(|e| e.design.placement as i8));
        feasible.extend(block.iter().map(|e| e.feasible()));
        status.extend(block.iter().map(|e| match e.outcome.status {
            Status::Ok => 0,
            Status::NoStart => 1,
            Status::Stall => 2,
            Status::StepLimit => 3,
        }));
        for e in block {
            finished.append(e.outcome.t_finish_s.is_some());
            thrust_ended.append(e.outcome.t_thrust_end_s.is_some());
            let bits = e.violations.bits();
            offsets.push_length(bits.count_ones() as usize);
            let mut b = bits;
            while b != 0 {
                items.push(b.trailing_zeros() as i8);
                b &= b - 1;
            }
        }
    }
    let float = |v: Vec<f64>| -> ArrayRef { Arc::new(Float64Array::from(v)) };
    let mut cols: Vec<ArrayRef> = Vec::with_capacity(33);
    cols.push(Arc::new(UInt64Array::from(sample_ids.to_vec())));
    if let Some(ids) = design_ids {
        assert_eq!(ids.len(), n, "one design id per evaluation");
        cols.push(Arc::new(Int64Array::from(ids.to_vec())));
    }
    cols.push(dict(placement, &d.placement));
    for v in [
        fl.tank_length,
        fl.tank_radius,
        fl.p0_gauge,
        fl.gear_radius,
        fl.stroke,
        fl.piston_radius,
    ] {
        cols.push(float(v));
    }
    cols.push(Arc::new(BooleanArray::from(feasible)));
    cols.push(dict(status, &d.status));
    cols.push(Arc::new(ListArray::new(
        d.element.clone(),
        offsets.finish(),
        dict(items, &d.constraint),
        None,
    )));
    for v in [
        fl.height_margin,
        fl.width_margin,
        fl.length_margin,
        fl.gear_margin,
        fl.slip_margin,
        fl.finish_margin,
        fl.track_end_margin,
        fl.bounds_margin,
    ] {
        cols.push(float(v));
    }
    cols.push(nullable(fl.t_finish, finished));
    cols.push(float(fl.x_stop));
    cols.push(float(fl.v_max));
    cols.push(nullable(fl.t_thrust_end, thrust_ended));
    for v in [fl.mass, fl.volume, fl.height, fl.length, fl.max_traction] {
        cols.push(float(v));
    }
    RecordBatch::try_new(schema_for(design_ids.is_some()), cols)
        .expect("the columns match the schema")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{evaluate, Design, Params, SimOptions};

    #[test]
    fn the_partition_column_is_not_in_the_files() {
        let names: Vec<String> = schema().fields().iter().map(|f| f.name().clone()).collect();
        assert_eq!(names[..2], ["sample_id", "placement"]);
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
