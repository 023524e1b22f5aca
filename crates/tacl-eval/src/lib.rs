//! Evaluation and experiments: the paper's protocols over a trained run
//! (`tacl eval`), each success rate with its Wilson 95 % interval, and the
//! experiment runner (`tacl experiment`) that trains several methods at
//! equal budget, evaluates their checkpoints and writes a report.

#![warn(missing_docs)]

pub mod error;
pub mod eval;
pub mod experiment;
pub mod protocol;
pub mod report;
pub mod rollout;
pub mod wilson;

pub use error::{EvalError, Result};
pub use eval::{EvalOptions, EvalReport, evaluate};
pub use protocol::{Protocol, ProtocolConfig, Trial};
pub use wilson::Rate;
