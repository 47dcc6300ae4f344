//! Named optimisation criteria: each builds the constraint families of one vertex star.
