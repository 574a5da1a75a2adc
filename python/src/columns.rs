//! The Arrow columns the Python layer hands over: the six float64 design columns in chunks
//! that line up (the caller's own buffers, not copied), and each text column as int32 indices
//! into a small string dictionary (every distinct name is parsed once).

use arrow_array::{make_array, Array, Float64Array, Int32Array, StringArray};
use arrow_data::ArrayData;
use arrow_pyarrow::PyArrowType;
use pyo3::PyResult;
use rayon::prelude::*;

use crate::errors::{bad, py_err};
use trainsweep::Error;

/// A column of the hand-over as the array type the Python layer promises.
fn typed<A: Array + Clone + 'static>(data: &ArrayData, what: &str) -> PyResult<A> {
    make_array(data.clone())
        .as_any()
        .downcast_ref::<A>()
        .cloned()
        .ok_or_else(|| {
            bad(format!(
                "{what}: expected another type from the Python layer, got {}",
                data.data_type()
            ))
        })
}

/// The six design columns, in chunks that cover the same rows in every column.
pub struct Numbers {
    /// The first row of each chunk, and the row count at the end.
    starts: Vec<usize>,
    chunks: Vec<[Float64Array; 6]>,
    /// Whether any design column holds a null.
    nulls: bool,
}

impl Numbers {
    /// `columns[k][c]`: chunk `c` of design column `k` (in `Var::ALL` order).
    pub fn new(columns: Vec<Vec<PyArrowType<ArrayData>>>) -> PyResult<Self> {
        let names = trainsweep::Var::ALL.map(|v| v.name());
        if columns.len() != names.len() || columns.iter().any(|c| c.len() != columns[0].len()) {
            return Err(crate::errors::InternalError::new_err(
                "the Python layer handed over design columns that do not line up",
            ));
        }
        let mut starts = vec![0];
        let mut chunks = Vec::with_capacity(columns[0].len());
        for c in 0..columns[0].len() {
            let chunk: Vec<Float64Array> = (0..names.len())
                .map(|k| typed(&columns[k][c].0, &format!("column {}", names[k])))
                .collect::<PyResult<_>>()?;
            let len = chunk[0].len();
            if let Some(k) = (0..names.len()).find(|&k| chunk[k].len() != len) {
                return Err(bad(format!(
                    "column {} has {} rows where {} has {len}",
                    names[k],
                    chunk[k].len(),
                    names[0]
                )));
            }
            starts.push(starts[c] + len);
            chunks.push(chunk.try_into().expect("six columns"));
        }
        let nulls = chunks
            .iter()
            .flatten()
            .any(|c: &Float64Array| c.null_count() > 0);
        Ok(Numbers {
            starts,
            chunks,
            nulls,
        })
    }

    pub fn rows(&self) -> usize {
        *self.starts.last().expect("at least the start")
    }

    /// The chunk holding `row`, and the row's place in it.
    fn at(&self, row: usize) -> (&[Float64Array; 6], usize) {
        let c = match self.chunks.len() {
            1 => 0,
            _ => self.starts.partition_point(|&s| s <= row) - 1,
        };
        (&self.chunks[c], row - self.starts[c])
    }

    /// The six values of `row`.
    pub fn values(&self, row: usize) -> [f64; 6] {
        let (chunk, i) = self.at(row);
        std::array::from_fn(|k| chunk[k].value(i))
    }

    /// The first design column whose value at `row` is null.
    pub fn null_at(&self, row: usize) -> Option<usize> {
        if !self.nulls {
            return None;
        }
        let (chunk, i) = self.at(row);
        (0..6).find(|&k| chunk[k].is_null(i))
    }
}

/// A text column as handed over: (indices, dictionary).
pub type TextColumn = (PyArrowType<ArrayData>, PyArrowType<ArrayData>);

/// Where each design's material or placement comes from: one value for every row, or a
/// dictionary-encoded column. (One of each per call: the size of the variants is no matter.)
#[allow(clippy::large_enum_variant)]
pub enum Names<T> {
    All(T),
    Column {
        keys: Int32Array,
        values: StringArray,
        /// Each dictionary value parsed, or why not.
        parsed: Vec<Result<T, Error>>,
    },
}

impl<T: Copy + Send + Sync + std::str::FromStr<Err = Error>> Names<T> {
    pub fn new(
        keyword: Option<String>,
        column: Option<TextColumn>,
        name: &str,
        rows: usize,
    ) -> PyResult<Self> {
        if let Some(k) = keyword {
            return Ok(Names::All(k.parse().map_err(py_err)?));
        }
        let Some((PyArrowType(keys), PyArrowType(values))) = column else {
            return Err(bad(format!(
                "column {name} is missing; give it as a column or as the keyword {name}="
            )));
        };
        let keys: Int32Array = typed(&keys, &format!("column {name}'s indices"))?;
        let values: StringArray = typed(&values, &format!("column {name}'s names"))?;
        if keys.len() != rows {
            return Err(bad(format!(
                "column {name} has {} rows where the design columns have {rows}",
                keys.len()
            )));
        }
        let parsed = (0..values.len())
            .map(|i| match values.is_null(i) {
                true => Err(Error::Input(format!(
                    "{name} is missing (null); give a name"
                ))),
                false => values.value(i).parse(),
            })
            .collect();
        Ok(Names::Column {
            keys,
            values,
            parsed,
        })
    }

    /// Every row's value (in parallel, on the current pool); `None` where the row's is
    /// missing or unknown ([`Names::get`] says why).
    pub fn resolve(&self, rows: usize) -> Vec<Option<T>> {
        match self {
            Names::All(v) => vec![Some(*v); rows],
            Names::Column { keys, parsed, .. } => (0..rows)
                .into_par_iter()
                .map(|row| match keys.is_null(row) {
                    true => None,
                    false => parsed.get(keys.value(row) as usize)?.as_ref().ok().copied(),
                })
                .collect(),
        }
    }

    /// Row `row`'s value, or why it has none.
    pub fn get(&self, row: usize, name: &str) -> Result<T, Error> {
        match self {
            Names::All(v) => Ok(*v),
            Names::Column { keys, .. } if keys.is_null(row) => Err(Error::Input(format!(
                "row {row}: {name} is missing (null); give a name"
            ))),
            Names::Column { keys, values, .. } => {
                let key = keys.value(row) as usize;
                if key >= values.len() {
                    return Err(Error::Internal(format!(
                        "row {row}: {name} index {key} is outside its dictionary of {}",
                        values.len()
                    )));
                }
                match values.is_null(key) {
                    true => Err(Error::Input(format!(
                        "row {row}: {name} is missing (null); give a name"
                    ))),
                    false => values
                        .value(key)
                        .parse()
                        .map_err(|e: Error| e.context(format!("row {row}"))),
                }
            }
        }
    }
}
