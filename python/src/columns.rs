//! The Arrow columns the Python layer hands over (six float64 columns, two string columns).

use arrow_array::{make_array, Array, Float64Array, StringArray};
use arrow_data::ArrayData;
use arrow_pyarrow::PyArrowType;
use pyo3::PyResult;
use rayon::prelude::*;

use crate::errors::{bad, py_err};
use trainsweep::Error;

pub fn float_column(data: &ArrayData, name: &str) -> PyResult<Float64Array> {
    make_array(data.clone())
        .as_any()
        .downcast_ref::<Float64Array>()
        .cloned()
        .ok_or_else(|| {
            bad(format!(
                "column {name}: expected float64 values from the Python layer, got {}",
                data.data_type()
            ))
        })
}

fn text_column(data: &ArrayData, name: &str) -> PyResult<StringArray> {
    make_array(data.clone())
        .as_any()
        .downcast_ref::<StringArray>()
        .cloned()
        .ok_or_else(|| {
            bad(format!(
                "column {name}: expected strings from the Python layer, got {}",
                data.data_type()
            ))
        })
}

/// Where each design's material or placement comes from: one value for every row, or a
/// column.
pub enum Names<T> {
    All(T),
    Column(StringArray),
}

impl<T: Copy + std::str::FromStr<Err = Error>> Names<T> {
    pub fn new(
        keyword: Option<String>,
        column: Option<PyArrowType<ArrayData>>,
        name: &str,
        rows: usize,
    ) -> PyResult<Self> {
        if let Some(k) = keyword {
            return Ok(Names::All(k.parse().map_err(py_err)?));
        }
        let Some(PyArrowType(col)) = column else {
            return Err(bad(format!(
                "column {name} is missing; give it as a column or as the keyword {name}="
            )));
        };
        let col = text_column(&col, name)?;
        if col.len() != rows {
            return Err(bad(format!(
                "column {name} has {} rows where the design columns have {rows}",
                col.len()
            )));
        }
        Ok(Names::Column(col))
    }

    /// Every row's value, each distinct name parsed once per run of equal names (in parallel,
    /// on the current pool); `None` where the row's is missing or unknown ([`Names::get`] says
    /// why).
    pub fn resolve(&self, rows: usize) -> Vec<Option<T>>
    where
        T: Send + Sync,
    {
        match self {
            Names::All(v) => vec![Some(*v); rows],
            Names::Column(c) => {
                let mut out = vec![None; rows];
                out.par_chunks_mut(1 << 14)
                    .enumerate()
                    .for_each(|(k, part)| {
                        let mut last: Option<(&str, Option<T>)> = None;
                        for (i, slot) in part.iter_mut().enumerate() {
                            let row = (k << 14) + i;
                            if c.is_null(row) {
                                continue;
                            }
                            let s = c.value(row);
                            *slot = match last {
                                Some((l, v)) if l == s => v,
                                _ => {
                                    let v = s.parse().ok();
                                    last = Some((s, v));
                                    v
                                }
                            };
                        }
                    });
                out
            }
        }
    }

    /// Row `row`'s value, or why it has none.
    pub fn get(&self, row: usize, name: &str) -> Result<T, Error> {
        match self {
            Names::All(v) => Ok(*v),
            Names::Column(c) if c.is_null(row) => Err(Error::Input(format!(
                "row {row}: {name} is missing (null); give a name"
            ))),
            Names::Column(c) => c
                .value(row)
                .parse()
                .map_err(|e: Error| e.context(format!("row {row}"))),
        }
    }
}
