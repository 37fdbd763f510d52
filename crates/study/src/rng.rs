//! The study's seeded generator: SplitMix64, [`exograsp_core::rng`]'s generator for the user
//! study, so that plans and synthetic data are identical for a given seed on every platform and
//! every version of this crate.

pub use exograsp_core::rng::SplitMix64;
