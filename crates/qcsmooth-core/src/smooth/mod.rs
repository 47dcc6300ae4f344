//! Sweep drivers: Laplacian, smart Laplacian, optimal placement, combined.
