//! One module per subcommand.

pub mod bench;
pub mod demo;
pub mod descriptors;
pub mod distill;
pub mod eval;
pub mod experiment;
pub mod export;
pub mod map;
pub mod plot;
pub mod render;
pub mod rollout;
pub mod train;
pub mod view;
