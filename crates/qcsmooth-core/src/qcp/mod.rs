//! Quasi-convex programming (paper, section 2): minimise t subject to q_i(x) <= t for nested
//! convex families q_i and a_j . x <= b_j for constant halfspaces. An LP-type problem of
//! combinatorial dimension at most d+1 (Lemma 2) for continuously shrinking families.

pub mod family;

pub use family::{Family, FamilyKind, Frac, Halfspace};
