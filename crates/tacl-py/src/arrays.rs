//! NumPy arrays in and out. Inputs are checked by name: a floating array of
//! the expected shape (float64 is converted, integers and objects are
//! refused), finite unless said otherwise.

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::errors::{type_err, value};

/// `obj` as float32 values with its shape; `shape` gives the expected sizes
/// (`None`: any) and so the number of dimensions.
pub fn floats(
    obj: &Bound<'_, PyAny>,
    name: &str,
    shape: &[Option<usize>],
    finite: bool,
) -> PyResult<(Vec<f32>, Vec<usize>)> {
    let np = obj.py().import("numpy")?;
    let arr = np.call_method1("asarray", (obj,))?;
    let kind: String = arr.getattr("dtype")?.getattr("kind")?.extract()?;
    if kind != "f" {
        let dtype = arr.getattr("dtype")?.str()?.to_string();
        return Err(type_err(format!(
            "{name}: expected a floating array (float32), got dtype {dtype}"
        )));
    }
    let arr = np.call_method1("ascontiguousarray", (arr, "float32"))?;
    let arr: PyReadonlyArrayDyn<'_, f32> = arr.extract()?;
    let got = arr.shape().to_vec();
    let fits = got.len() == shape.len()
        && got
            .iter()
            .zip(shape)
            .all(|(g, s)| s.is_none_or(|s| s == *g));
    if !fits {
        let want: Vec<String> = shape
            .iter()
            .map(|s| s.map_or("any".to_string(), |s| s.to_string()))
            .collect();
        return Err(value(format!(
            "{name}: expected shape ({}), got {got:?}",
            want.join(", ")
        )));
    }
    let v = arr.as_slice().map_err(value)?.to_vec();
    if finite && let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(value(format!(
            "{name}: value {} at flat index {i} is not finite",
            v[i]
        )));
    }
    Ok((v, got))
}

/// Waypoints `(n, 2)` in metres, at least two.
pub fn waypoints(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<[f32; 2]>> {
    let (v, s) = floats(obj, name, &[None, Some(2)], true)?;
    if s[0] < 2 {
        return Err(value(format!(
            "{name}: {} waypoints given, at least 2 needed",
            s[0]
        )));
    }
    Ok(v.chunks(2).map(|c| [c[0], c[1]]).collect())
}

/// A new array of `shape` from `v` (row-major).
pub fn array<'py, T: numpy::Element>(
    py: Python<'py>,
    v: Vec<T>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyAny>> {
    Ok(PyArray1::from_vec(py, v)
        .reshape(shape.to_vec())?
        .into_any())
}

/// Waypoints as a `(n, 2)` float32 array.
pub fn waypoint_array<'py>(py: Python<'py>, w: &[[f32; 2]]) -> PyResult<Bound<'py, PyAny>> {
    array(py, w.iter().flatten().copied().collect(), &[w.len(), 2])
}
