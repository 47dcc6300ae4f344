//! The one error type of the core crate. Every message is a single line that names the
//! offending element or vertex ids, so that the CLI can print it as it is.

use thiserror::Error as ThisError;

/// Errors raised by mesh construction, validation and smoothing.
#[derive(Debug, Clone, PartialEq, ThisError)]
pub enum Error {
    /// The mesh has no vertices or no cells.
    #[error("empty mesh: {0}")]
    Empty(String),
    /// Coordinates too large, or a mesh too small, for its measures to stay finite and
    /// nonzero in double precision ([`crate::mesh::MAX_COORD`], [`crate::mesh::MIN_EXTENT`]).
    #[error("coordinates out of range: {0}")]
    CoordinateRange(String),
    /// A coordinate is NaN or infinite.
    #[error("non-finite coordinate at vertex {vertex}")]
    NonFinite {
        /// First offending vertex.
        vertex: usize,
    },
    /// A cell refers to a vertex that does not exist.
    #[error("cell {cell} refers to vertex {index}, but the mesh has {n_vertices} vertices")]
    IndexOutOfRange {
        /// Offending cell.
        cell: usize,
        /// Offending index.
        index: i64,
        /// Number of vertices.
        n_vertices: usize,
    },
    /// Cell kinds that cannot be smoothed together, or in this dimension.
    #[error("unsupported cells: {0}")]
    Unsupported(String),
    /// A 3-coordinate surface mesh that does not lie in one plane.
    #[error("surface mesh is not planar: {0}")]
    NotPlanar(String),
    /// Edges (2D) or faces (3D) shared by more than two cells.
    #[error("non-manifold mesh: {0}")]
    NonManifold(String),
    /// Inverted elements in the input (and `allow_inverted` was not set).
    #[error("inverted elements in the input: {0}")]
    Inverted(String),
    /// Invalid option value.
    #[error("invalid option: {0}")]
    InvalidOption(String),
    /// A collective operation of a distributed run failed (a process gave arrays of the
    /// wrong size, or its communication layer raised).
    #[error("collective operation failed: {0}")]
    Collective(String),
    /// The run was interrupted by the progress callback (e.g. Ctrl-C).
    #[error("interrupted")]
    Interrupted,
}

/// Result alias of the core crate.
pub type Result<T> = std::result::Result<T, Error>;

/// Formats at most `max` ids followed by "... (N in all)".
pub fn format_ids(ids: &[usize], max: usize) -> String {
    let shown: Vec<String> = ids.iter().take(max).map(|i| i.to_string()).collect();
    if ids.len() > max {
        format!("{} ... ({} in all)", shown.join(", "), ids.len())
    } else {
        shown.join(", ")
    }
}
