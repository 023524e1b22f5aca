//! One module per subcommand.

pub mod demo;
pub mod map;
