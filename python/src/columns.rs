//! The Arrow columns the Python layer hands over (six float64 columns, two string columns)
//! and the material/placement dictionary of the result.

use std::sync::Arc;

use arrow_array::types::Int8Type;
use arrow_array::{
    make_array, Array, ArrayRef, DictionaryArray, Float64Array, Int8Array, StringArray,
};
use arrow_data::ArrayData;
use arrow_pyarrow::PyArrowType;
use pyo3::PyResult;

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

pub fn name_dictionary(keys: Vec<i8>, names: Vec<&'static str>) -> ArrayRef {
    Arc::new(DictionaryArray::<Int8Type>::new(
        Int8Array::from(keys),
        Arc::new(StringArray::from(names)),
    ))
}
