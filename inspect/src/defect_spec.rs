//! The `KIND:key=value,…` syntax of `--defect` (and the capture's `defect`
//! parameter), shared by the parsers of every kind: fields after the kind's
//! prefix, unknown keys refused, and errors that name the text and the syntax
//! expected.

use nalgebra::{Point3, Vector3};

use crate::{Error, Result};

/// One defect text's fields, with the kind's syntax for its errors.
pub(crate) struct DefectSpec<'a> {
    text: &'a str,
    syntax: &'static str,
    fields: Vec<(String, Vec<f64>)>,
}

impl<'a> DefectSpec<'a> {
    /// `text` as `KIND:` followed by fields of `keys` only; `syntax` is the
    /// form every error names (`bend:hinge_mm=x,y,z,…`).
    pub fn parse(
        text: &'a str,
        kind: &str,
        syntax: &'static str,
        keys: &[&str],
    ) -> Result<DefectSpec<'a>> {
        let rest = text
            .strip_prefix(kind)
            .and_then(|r| r.strip_prefix(':'))
            .ok_or_else(|| error(text, syntax, format!("not a `{kind}:` defect")))?;
        DefectSpec::fields(text, rest, syntax, keys)
    }

    /// The fields `rest` of `text` (whose kind the caller has read).
    pub fn fields(
        text: &'a str,
        rest: &str,
        syntax: &'static str,
        keys: &[&str],
    ) -> Result<DefectSpec<'a>> {
        let fields = key_values(rest).map_err(|e| error(text, syntax, e))?;
        let spec = DefectSpec {
            text,
            syntax,
            fields,
        };
        if let Some((k, _)) = spec
            .fields
            .iter()
            .find(|(k, _)| !keys.contains(&k.as_str()))
        {
            return Err(spec.error(format!("unknown key `{k}`")));
        }
        Ok(spec)
    }

    /// An error about this text, naming it and the syntax.
    pub fn error(&self, reason: impl Into<String>) -> Error {
        error(self.text, self.syntax, reason.into())
    }

    /// The values of `key`, if given.
    pub fn get(&self, key: &str) -> Option<&[f64]> {
        self.fields
            .iter()
            .find(|f| f.0 == key)
            .map(|f| f.1.as_slice())
    }

    /// The point `KEY=x,y,z` (metres) or `KEY_mm=x,y,z`; `None` when neither
    /// is given.
    pub fn point(&self, key: &str) -> Result<Option<Point3<f64>>> {
        let v: Vec<f64> = match (self.get(key), self.get(&format!("{key}_mm"))) {
            (None, None) => return Ok(None),
            (Some(c), None) => c.to_vec(),
            (None, Some(c)) => c.iter().map(|v| v * 1e-3).collect(),
            _ => return Err(self.error(format!("give at most one of {key}= (m) or {key}_mm="))),
        };
        match v[..] {
            [x, y, z] => Ok(Some(Point3::new(x, y, z))),
            _ => Err(self.error(format!("{key} needs 3 numbers, got {}", v.len()))),
        }
    }

    /// The point `KEY` as [`DefectSpec::point`], required.
    pub fn required_point(&self, key: &str) -> Result<Point3<f64>> {
        self.point(key)?
            .ok_or_else(|| self.error(format!("give one of {key}= (m) or {key}_mm=")))
    }

    /// `KEY_mm=V`, one positive number, in metres.
    pub fn positive_mm(&self, key: &str) -> Result<f64> {
        match self.get(key) {
            Some([v]) if *v > 0.0 => Ok(*v * 1e-3),
            Some(_) => Err(self.error(format!("`{key}` needs one positive number"))),
            None => Err(self.error(format!("missing `{key}`"))),
        }
    }

    /// The vector `KEY=x,y,z`, if given.
    pub fn vector(&self, key: &str) -> Result<Option<Vector3<f64>>> {
        match self.get(key) {
            None => Ok(None),
            Some([x, y, z]) => Ok(Some(Vector3::new(*x, *y, *z))),
            Some(v) => Err(self.error(format!("`{key}` needs 3 numbers, got {}", v.len()))),
        }
    }

    /// The vector `KEY`, required.
    pub fn required_vector(&self, key: &str) -> Result<Vector3<f64>> {
        self.vector(key)?
            .ok_or_else(|| self.error(format!("missing `{key}`")))
    }
}

/// The error of a defect text `text` of the form `syntax`.
pub(crate) fn error(text: &str, syntax: &str, reason: String) -> Error {
    Error::invalid(
        "--defect",
        format!("{reason} (in `{text}`; expected {syntax})"),
    )
}

/// `key=v[,v…],key=v…` as (key, values): a value without a key extends the
/// key before it (`centre=1,2,3`). Every value must be a finite number.
fn key_values(s: &str) -> std::result::Result<Vec<(String, Vec<f64>)>, String> {
    let mut fields: Vec<(String, Vec<f64>)> = Vec::new();
    for tok in s.split(',') {
        let (key, val) = match tok.split_once('=') {
            Some((k, v)) => (Some(k.trim().to_string()), v),
            None => (None, tok),
        };
        let v: f64 = val
            .trim()
            .parse()
            .map_err(|_| format!("`{}` is not a number", val.trim()))?;
        if !v.is_finite() {
            return Err(format!("`{v}` is not finite"));
        }
        match (key, fields.last_mut()) {
            (Some(k), _) => fields.push((k, vec![v])),
            (None, Some(last)) => last.1.push(v),
            (None, None) => return Err("a value without a key".into()),
        }
    }
    Ok(fields)
}
