//! A configuration from Python: `None` (the defaults), a `dict` shaped like
//! the TOML file, TOML text, or the path of a TOML file. A run configuration
//! is read by tacl-train's `TrainConfig`, a distillation's by tacl-distill's
//! `DistillConfig`, each with its field names, defaults, ranges and error
//! messages.

use std::path::{Path, PathBuf};

use pyo3::prelude::*;
use pyo3::types::PyDict;
use tacl_student::config::DistillConfig;
use tacl_train::TrainConfig;

use crate::errors;

/// A configuration type: its defaults, its file reader and its text reader.
pub trait Readable: Default + Sized {
    fn load(path: &Path) -> tacl_train::Result<Self>;
    fn from_toml(text: &str, what: &Path) -> tacl_train::Result<Self>;
}

impl Readable for TrainConfig {
    fn load(path: &Path) -> tacl_train::Result<Self> {
        TrainConfig::load(path)
    }
    fn from_toml(text: &str, what: &Path) -> tacl_train::Result<Self> {
        TrainConfig::from_toml(text, what, None)
    }
}

impl Readable for DistillConfig {
    fn load(path: &Path) -> tacl_train::Result<Self> {
        DistillConfig::load(path)
    }
    fn from_toml(text: &str, what: &Path) -> tacl_train::Result<Self> {
        DistillConfig::from_toml(text, what, None)
    }
}

/// Reads `obj` as a run configuration.
pub fn read(obj: Option<&Bound<'_, PyAny>>) -> PyResult<TrainConfig> {
    read_as(obj)
}

/// Reads `obj` as a configuration of type `T`.
pub fn read_as<T: Readable>(obj: Option<&Bound<'_, PyAny>>) -> PyResult<T> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(T::default());
    };
    let py = obj.py();
    let path_type = py.import("pathlib")?.getattr("PurePath")?;
    if obj.is_instance(&path_type)? {
        let p: PathBuf = obj.extract()?;
        return T::load(&p).map_err(errors::train);
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let json: String = py.import("json")?.call_method1("dumps", (d,))?.extract()?;
        let v: serde_json::Value = serde_json::from_str(&json).map_err(errors::value)?;
        let t = toml::Value::try_from(v)
            .map_err(|e| errors::value(format!("configuration dict: {e}")))?;
        let text =
            toml::to_string(&t).map_err(|e| errors::value(format!("configuration dict: {e}")))?;
        return T::from_toml(&text, Path::new("<dict>")).map_err(errors::train);
    }
    let text: String = obj.extract().map_err(|_| {
        errors::type_err("config: expected None, a dict, TOML text or a pathlib.Path")
    })?;
    let p = Path::new(&text);
    if !text.contains('\n') && text.ends_with(".toml") {
        return T::load(p).map_err(errors::train);
    }
    T::from_toml(&text, Path::new("<string>")).map_err(errors::train)
}

/// The default run configuration as TOML text (every table and field).
#[pyfunction]
pub fn default_config() -> PyResult<String> {
    toml::to_string(&TrainConfig::default()).map_err(errors::value)
}
