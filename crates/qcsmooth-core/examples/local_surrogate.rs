//! Which quasi-convex surrogate gives the local criteria their best start
//! (`criteria::spatial::local`): for each local criterion and each candidate surrogate, the
//! multi-start local method with that surrogate's optimum as the second start, on random
//! 20- and 80-tet stars; printed per (criterion, surrogate): the mean final objective and the
//! share of stars where that surrogate reached the best final objective of all candidates
//! (within 1e-9 relative).
//!
//! `cargo run --release --example local_surrogate -- [STARS]`
//!
//! Measured with 40 stars (`-- 40`): for every local criterion all candidates (no
//! surrogate, `min-solid-angle`, `min-mean-ratio`, `min-external-dihedral`, the solid angle
//! mixed with the external dihedral; six descents each) end at the same mean objective to six
//! digits (min-dihedral 4.471167, min-sine-dihedral 1.810415, max-dihedral 2.894401,
//! min-radius-ratio 2.154822). Descending from the two best starts only (`solve_local`, 40
//! iterations to 1e-7) keeps those means (max-dihedral 2.895063: one star of 40 lands in a
//! worse basin) and reaches the best of all candidates within 1e-9 relative on 72-88% of the
//! stars (the others differ by the looser stopping threshold).

use qcsmooth_core::criteria::spatial::local::{local_starts, solve_local, solve_local_from};
use qcsmooth_core::criteria::spatial::program::simplex_star_program_terms_into;
use qcsmooth_core::criteria::spatial::{simplex_star_program, SimplexProgram};
use qcsmooth_core::criteria::{Criterion, Spec};
use qcsmooth_core::mesh::generate::icosahedral_star;
use qcsmooth_core::qcp;

fn main() {
    let n: u64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(100);
    use Criterion as C;
    let candidates: Vec<(&str, Vec<(Criterion, f64)>)> = vec![
        ("none", vec![]),
        ("min-solid-angle", vec![(C::MinSolidAngle, 1.0)]),
        ("min-mean-ratio", vec![(C::MinMeanRatio, 1.0)]),
        ("min-external-dihedral", vec![(C::MinExternalDihedral, 1.0)]),
        (
            "min-solid-angle+min-external-dihedral",
            vec![(C::MinSolidAngle, 1.0), (C::MinExternalDihedral, 1.0)],
        ),
    ];
    for crit in [C::MinDihedral, C::MinSineDihedral, C::MaxDihedral, C::MinRadiusRatio] {
        let names: Vec<&str> = candidates
            .iter()
            .map(|c| c.0)
            .chain([
                "current-only",
                "min-solid-angle-only",
                "best-start-only",
                "best-two-starts",
                "solve_local",
            ])
            .collect();
        let mut sum = vec![0.0; names.len()];
        let mut best = vec![0usize; names.len()];
        for s in 0..n {
            let m = icosahedral_star(7000 + s, s % 4 == 0, s % 5 == 0);
            let spec = Spec::parse(&[(crit.name().to_string(), 1.0)], &m).unwrap();
            let prog: SimplexProgram<3> = simplex_star_program(&m, 0, &spec);
            let t: Vec<f64> = candidates
                .iter()
                .map(|(_, terms)| {
                    let ys = if terms.is_empty() {
                        None
                    } else {
                        let mut sur = SimplexProgram::default();
                        simplex_star_program_terms_into(&m, 0, &spec, terms, &mut sur);
                        Some(qcp::solve(&sur.pieces, &sur.kernel, [0.0; 3], &Default::default()).x)
                    };
                    prog.objective(&solve_local_from(&prog, &local_starts(&prog, ys), 6).x)
                })
                .collect();
            // The starts themselves: the current position only, the surrogate (min-solid-angle)
            // only, and a single descent from the best start.
            let mut t = t;
            let mut sur = SimplexProgram::default();
            simplex_star_program_terms_into(&m, 0, &spec, &candidates[1].1, &mut sur);
            let ys = qcp::solve(&sur.pieces, &sur.kernel, [0.0; 3], &Default::default()).x;
            let starts = local_starts(&prog, Some(ys));
            t.push(prog.objective(&solve_local_from(&prog, &starts[..1], 1).x));
            t.push(prog.objective(&solve_local_from(&prog, &starts[1..2], 1).x));
            t.push(prog.objective(&solve_local_from(&prog, &starts, 1).x));
            t.push(prog.objective(&solve_local_from(&prog, &starts, 2).x));
            t.push(prog.objective(&solve_local(&prog, Some(ys)).x));
            let lo = t.iter().copied().fold(f64::INFINITY, f64::min);
            for (i, &ti) in t.iter().enumerate() {
                sum[i] += ti;
                if ti <= lo + 1e-9 * (1.0 + lo.abs()) {
                    best[i] += 1;
                }
            }
        }
        for (i, name) in names.iter().enumerate() {
            println!(
                "{{\"criterion\":\"{}\",\"surrogate\":\"{}\",\"mean\":{:.6},\"share_best\":{:.3}}}",
                crit.name(),
                name,
                sum[i] / n as f64,
                best[i] as f64 / n as f64
            );
        }
    }
}
