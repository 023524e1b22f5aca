//! The one range check of every configuration in the workspace: a field
//! outside its documented range is named with the value and the range.
//! Each crate's error type takes a [`RangeError`] into its configuration
//! error (`?` converts it).

/// A field's value outside its range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("field `{field}`: {reason}")]
pub struct RangeError {
    /// Dotted field name.
    pub field: String,
    /// The value and the valid range.
    pub reason: String,
}

/// `Ok` when `ok`; otherwise the error of `field`: `v` is outside `range`.
pub fn check(
    field: &str,
    ok: bool,
    range: &str,
    v: impl std::fmt::Display,
) -> Result<(), RangeError> {
    if ok {
        Ok(())
    } else {
        Err(RangeError {
            field: field.into(),
            reason: format!("{v} is outside the range {range}"),
        })
    }
}
