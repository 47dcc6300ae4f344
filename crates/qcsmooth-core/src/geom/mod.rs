//! Small fixed-size geometry: vectors as `[f64; D]`, exact orientation predicates, tiny solves.
//!
//! Naming policy: functions whose name starts with `orient` are exact predicates (their sign is
//! always right, computed with the `robust` crate's adaptive arithmetic); everything else is an
//! ordinary floating-point construction.

pub mod predicates;
pub mod rng;
pub mod vec;

pub use predicates::{orient2d, orient3d, Sign};
pub use rng::SplitMix64;
pub use vec::*;
