//! Small fixed-size geometry: vectors as `[f64; D]`, exact orientation predicates, tiny solves.
//!
//! Naming policy: functions whose name starts with `orient` are exact predicates (their sign is
//! always right: `orient2d` and `orient3d` through the `robust` crate's adaptive arithmetic,
//! `orient_nd` in any dimension through a proved floating-point filter and a big-integer
//! fallback); everything else is an ordinary floating-point construction.

pub mod orient_nd;
pub mod predicates;
pub mod rng;
pub mod roots;
pub mod vec;

pub use orient_nd::orient_nd;
pub use predicates::{orient2d, orient3d, Sign};
pub use rng::SplitMix64;
pub use roots::cbrt;
pub use vec::*;
