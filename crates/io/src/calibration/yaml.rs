//! YAML as the calibration tools write it (OpenCV `FileStorage`, ROS `camera_info`, Kalibr
//! `camchain.yaml`, EuRoC `sensor.yaml`): loading, numbers, matrices and lists.

use std::path::Path;

use yaml_rust2::{Yaml, YamlLoader};

use crate::IoError;

/// The first document of a YAML text. OpenCV starts its files with `%YAML:1.0`, which is not a
/// YAML directive: that line is blanked (keeping the line numbers).
pub fn load_yaml(path: &Path, text: &str) -> Result<Yaml, IoError> {
    let text: String = text
        .lines()
        .map(|l| if l.starts_with("%YAML") { "" } else { l })
        .collect::<Vec<_>>()
        .join("\n");
    let docs = YamlLoader::load_from_str(&text)
        .map_err(|e| IoError::parse(path, e.marker().line().max(1), format!("not YAML: {e}")))?;
    docs.into_iter()
        .next()
        .filter(|d| !d.is_null())
        .ok_or_else(|| IoError::layout(path, "empty file"))
}

/// A number of a YAML value (integers included).
pub(super) fn number(y: &Yaml) -> Option<f64> {
    match y {
        Yaml::Real(s) => s.parse().ok(),
        Yaml::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// The numbers of a YAML list.
pub fn numbers(y: &Yaml) -> Option<Vec<f64>> {
    y.as_vec()?.iter().map(number).collect()
}

/// The numbers of a matrix written as OpenCV and ROS write them (`{rows, cols, data}`), or as
/// a plain list; `None` when the key is absent. A `rows` x `cols` that disagrees with `data`
/// is an error.
pub(super) fn matrix(path: &Path, doc: &Yaml, key: &str) -> Result<Option<Vec<f64>>, IoError> {
    let y = &doc[key];
    if y.is_badvalue() || y.is_null() {
        return Ok(None);
    }
    let bad = || {
        IoError::layout(
            path,
            format!("`{key}` is not a list of numbers or a {{rows, cols, data}} matrix"),
        )
    };
    if let Some(v) = numbers(y) {
        return Ok(Some(v));
    }
    let data = numbers(&y["data"]).ok_or_else(bad)?;
    if let (Some(r), Some(c)) = (number(&y["rows"]), number(&y["cols"])) {
        if r * c != data.len() as f64 {
            return Err(IoError::layout(
                path,
                format!("`{key}` is {r}x{c} but holds {} numbers", data.len()),
            ));
        }
    }
    Ok(Some(data))
}

/// The first of `keys` present in `doc`.
pub(super) fn first_key<'a>(doc: &Yaml, keys: &[&'a str]) -> Option<&'a str> {
    keys.iter()
        .copied()
        .find(|k| !doc[*k].is_badvalue() && !doc[*k].is_null())
}

/// A list of exactly `len` numbers under `key`.
pub(super) fn list(path: &Path, doc: &Yaml, key: &str, len: usize) -> Result<Vec<f64>, IoError> {
    let v = numbers(&doc[key]).ok_or_else(|| {
        IoError::layout(path, format!("`{key}` is missing or not a list of numbers"))
    })?;
    if v.len() != len {
        return Err(IoError::layout(
            path,
            format!("`{key}` has {} numbers, expected {len}", v.len()),
        ));
    }
    Ok(v)
}
