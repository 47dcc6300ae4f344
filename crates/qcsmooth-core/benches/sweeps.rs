//! Sweep throughput benchmarks (criterion).
fn main() {}
