//! One module per subcommand.

pub mod args;
pub mod config;
pub mod demo;
pub mod detect;
pub mod eval;
pub mod link;
#[cfg(feature = "zenoh")]
pub mod node;
pub mod record;
pub mod render;
pub mod run;
pub mod sim;
pub mod study;
pub mod virtual_mcu;
