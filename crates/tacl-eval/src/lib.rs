//! Evaluation: the paper's protocols over a trained run (`tacl eval`), each
//! success rate with its Wilson 95 % interval.
//!
//! * [`protocol`]: the protocols and their trials;
//! * [`rollout`]: trials through the vectorised environments;
//! * [`eval`]: one protocol on one checkpoint, its report;
//! * [`groups`]: rates per group of trials, how segments ended;
//! * [`wilson`]: rates with their intervals.

#![warn(missing_docs)]

pub mod error;
pub mod eval;
pub mod groups;
pub mod protocol;
pub mod rollout;
pub mod wilson;

pub use error::{EvalError, Result};
pub use eval::{EvalOptions, EvalReport, evaluate, write_json};
pub use protocol::{Protocol, ProtocolConfig, Trial};
pub use wilson::Rate;
