//! `monocle.Config`: every tunable of the pipeline (`monocle_pipeline::PipelineConfig`), read
//! and set as attributes (`config.features.max_corners = 500`), validated on every change
//! exactly as `monocle run --config` validates a file, with the same messages.

use std::path::PathBuf;

use monocle_pipeline::PipelineConfig;
use pyo3::exceptions::PyAttributeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyFloat, PyInt, PyList, PyString};

use crate::convert::value_error;

/// The pipeline's configuration: the defaults, or a TOML file (`Config.from_toml`). Sections
/// (`features`, `tracking`, `bootstrap`, `localisation`, `mapping`, `keyframes`, `ba`,
/// `loop_closure`) are
/// attributes whose keys are attributes in turn; `seed` is a key of its own.
#[pyclass(module = "monocle")]
#[derive(Clone)]
pub struct Config {
    pub inner: PipelineConfig,
}

/// One section of a [`Config`], whose keys are its attributes; setting one changes the config.
#[pyclass(module = "monocle")]
pub struct ConfigSection {
    config: Py<Config>,
    section: String,
}

/// The config as a TOML table.
fn table(config: &PipelineConfig) -> PyResult<toml::Table> {
    toml::Table::try_from(config).map_err(value_error)
}

/// A TOML value as a Python object.
fn to_python(py: Python<'_>, v: &toml::Value) -> PyResult<Py<PyAny>> {
    Ok(match v {
        toml::Value::String(s) => s.into_pyobject(py)?.into_any().unbind(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any().unbind(),
        toml::Value::Float(f) => shortest(*f).into_pyobject(py)?.into_any().unbind(),
        toml::Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any().unbind(),
        toml::Value::Array(a) => {
            let items = a
                .iter()
                .map(|x| to_python(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any().unbind()
        }
        other => other.to_string().into_pyobject(py)?.into_any().unbind(),
    })
}

/// The value as the user wrote it: most tunables are f32, which the TOML tree carries as the
/// f64 of the f32 (0.04 as 0.03999999910593033); such a value reads as the f32's shortest
/// decimal (0.04), which parses back to the same f32.
fn shortest(f: f64) -> f64 {
    let single = f as f32;
    if f64::from(single) == f && f.is_finite() {
        single.to_string().parse().unwrap_or(f)
    } else {
        f
    }
}

/// A Python scalar (or list of scalars) as a TOML value.
fn from_python(key: &str, v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        let i: i64 = v
            .extract()
            .map_err(|_| value_error(format!("config key `{key}`: {v} does not fit in 64 bits")))?;
        return Ok(toml::Value::Integer(i));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if let Ok(list) = v.cast::<PyList>() {
        return Ok(toml::Value::Array(
            list.iter()
                .map(|x| from_python(key, &x))
                .collect::<PyResult<_>>()?,
        ));
    }
    Err(value_error(format!(
        "config key `{key}`: a {} is not a config value (bool, int, float, str or list)",
        v.get_type().name()?
    )))
}

/// The config with `path` (a key, or section.key) set to `value`, parsed and validated as a
/// config file would be.
fn with_value(
    config: &PipelineConfig,
    path: &[&str],
    value: toml::Value,
) -> PyResult<PipelineConfig> {
    let mut root = table(config)?;
    let dotted = path.join(".");
    let mut t = &mut root;
    for section in &path[..path.len() - 1] {
        t = t
            .get_mut(*section)
            .and_then(toml::Value::as_table_mut)
            .ok_or_else(|| value_error(format!("config has no section `{section}`")))?;
    }
    let key = path[path.len() - 1];
    match t.get(key) {
        Some(toml::Value::Table(_)) => {
            return Err(value_error(format!(
                "`{dotted}` is a section: set its keys, e.g. config.{dotted}.<key> = …"
            )))
        }
        None => {
            let known: Vec<&str> = t.keys().map(String::as_str).collect();
            return Err(PyAttributeError::new_err(format!(
                "config has no key `{dotted}` (known here: {})",
                known.join(", ")
            )));
        }
        Some(_) => {}
    }
    t.insert(key.to_string(), value);
    let text = toml::to_string(&root).map_err(value_error)?;
    PipelineConfig::from_toml_str("config", &text).map_err(|e| match e {
        // A value of the wrong type: the parser's message, named by the key.
        monocle_pipeline::ConfigError::Parse { message, .. } => {
            value_error(format!("config key `{dotted}`: {message}"))
        }
        other => value_error(other),
    })
}

/// The value (or section) at `path` of `config`.
fn get(py: Python<'_>, config: &PipelineConfig, path: &[&str]) -> PyResult<Option<Py<PyAny>>> {
    let root = toml::Value::Table(table(config)?);
    let mut v = &root;
    for p in path {
        match v.get(*p) {
            Some(next) => v = next,
            None => return Ok(None),
        }
    }
    Ok(match v {
        toml::Value::Table(_) => None,
        other => Some(to_python(py, other)?),
    })
}

/// The keys of `config` at `path` (sections and keys).
fn keys(config: &PipelineConfig, path: &[&str]) -> PyResult<Vec<String>> {
    let root = toml::Value::Table(table(config)?);
    let mut v = &root;
    for p in path {
        v = v.get(*p).unwrap_or(&root);
    }
    Ok(v.as_table()
        .map(|t| t.keys().cloned().collect())
        .unwrap_or_default())
}

#[pymethods]
impl Config {
    /// The defaults (`configs/default.toml`).
    #[new]
    fn new() -> Self {
        Self {
            inner: PipelineConfig::default(),
        }
    }

    /// Reads a TOML config (every key optional; unknown keys and out-of-range values raise
    /// `ValueError`, naming the key and line).
    #[staticmethod]
    fn from_toml(path: PathBuf) -> PyResult<Self> {
        Ok(Self {
            inner: PipelineConfig::load(&path).map_err(value_error)?,
        })
    }

    /// Parses TOML text, as `from_toml` does a file.
    #[staticmethod]
    fn from_toml_str(text: &str) -> PyResult<Self> {
        Ok(Self {
            inner: PipelineConfig::from_toml_str("config", text).map_err(value_error)?,
        })
    }

    /// The whole config as TOML (what `monocle run` writes to config.toml).
    fn to_toml(&self) -> String {
        self.inner.to_toml_string()
    }

    fn __getattr__(slf: &Bound<'_, Self>, name: &str) -> PyResult<Py<PyAny>> {
        let py = slf.py();
        let config = slf.borrow().inner.clone();
        if let Some(v) = get(py, &config, &[name])? {
            return Ok(v);
        }
        if keys(&config, &[])?.iter().any(|k| k == name) {
            let section = ConfigSection {
                config: slf.clone().unbind(),
                section: name.to_string(),
            };
            return Ok(Py::new(py, section)?.into_any());
        }
        Err(PyAttributeError::new_err(format!(
            "config has no section or key `{name}`"
        )))
    }

    fn __setattr__(&mut self, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let v = from_python(name, value)?;
        self.inner = with_value(&self.inner, &[name], v)?;
        Ok(())
    }

    fn __dir__(&self) -> PyResult<Vec<String>> {
        let mut k = keys(&self.inner, &[])?;
        k.extend(["from_toml", "from_toml_str", "to_toml"].map(String::from));
        Ok(k)
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }

    fn __repr__(&self) -> String {
        format!("Config(seed={}, …)", self.inner.seed)
    }
}

#[pymethods]
impl ConfigSection {
    fn __getattr__(&self, py: Python<'_>, name: &str) -> PyResult<Py<PyAny>> {
        let config = self.config.borrow(py).inner.clone();
        get(py, &config, &[&self.section, name])?.ok_or_else(|| {
            PyAttributeError::new_err(format!(
                "config has no key `{}.{name}` (known here: {})",
                self.section,
                keys(&config, &[&self.section])
                    .unwrap_or_default()
                    .join(", ")
            ))
        })
    }

    fn __setattr__(&self, py: Python<'_>, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let dotted = format!("{}.{name}", self.section);
        let v = from_python(&dotted, value)?;
        let mut config = self.config.borrow_mut(py);
        config.inner = with_value(&config.inner, &[&self.section, name], v)?;
        Ok(())
    }

    fn __dir__(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        keys(&self.config.borrow(py).inner, &[&self.section])
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let config = self.config.borrow(py).inner.clone();
        let root = table(&config)?;
        let body = root
            .get(&self.section)
            .map(|v| v.to_string())
            .unwrap_or_default();
        Ok(format!("[{}]\n{body}", self.section))
    }
}
