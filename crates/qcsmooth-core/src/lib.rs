//! qcsmooth-core: optimal point placement for mesh smoothing.
//!
//! Implements Amenta, Bern and Eppstein, "Optimal point placement for mesh smoothing",
//! J. Algorithms 30 (1999) 302-322: for one free vertex, the placement minimising the worst
//! quality over its star is a quasi-convex program (an LP-type problem of dimension d+1),
//! solved to its global optimum.
//!
//! Module graph (see ARCHITECTURE.md):
//! `geom` <- `mesh` <- `quality` <- `criteria` <- `smooth`; `qcp` depends on `geom` only.

pub mod criteria;
pub mod error;
pub mod geom;
pub mod mesh;
pub mod options;
pub mod qcp;
pub mod quality;
pub mod smooth;

pub use error::{Error, Result};
pub use mesh::{CellKind, Mesh};
pub use options::{Method, SmoothOptions};
