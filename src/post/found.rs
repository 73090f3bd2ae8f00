//! A result that is either computed or absent for a stated reason; in JSON a value, or
//! `{"value": null, "reason": "..."}` so that no number is invented when the data are too few.

use serde::Serialize;

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Found<T> {
    Value(T),
    Missing { value: (), reason: String },
}

impl<T> Found<T> {
    pub fn missing(reason: String) -> Self {
        Found::Missing { value: (), reason }
    }

    pub fn value(&self) -> Option<&T> {
        match self {
            Found::Value(v) => Some(v),
            Found::Missing { .. } => None,
        }
    }

    pub fn reason(&self) -> Option<&str> {
        match self {
            Found::Value(_) => None,
            Found::Missing { reason, .. } => Some(reason),
        }
    }

    /// `Some(v)` as a value, `None` as missing with `reason`.
    pub fn from_option(v: Option<T>, reason: impl FnOnce() -> String) -> Self {
        match v {
            Some(v) => Found::Value(v),
            None => Found::missing(reason()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_serialises_as_null_with_a_reason() {
        let m: Found<f64> = Found::missing("too few events".into());
        assert_eq!(
            serde_json::to_string(&m).unwrap(),
            r#"{"value":null,"reason":"too few events"}"#
        );
        assert_eq!(serde_json::to_string(&Found::Value(2.5)).unwrap(), "2.5");
    }
}
