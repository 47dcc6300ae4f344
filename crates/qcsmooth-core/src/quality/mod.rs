//! Element quality measures (what an element *is*): one module per element kind.
