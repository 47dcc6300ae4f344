//! Unit tests of the circle solver's internals: the closed-form solves, the scans, the prediction,
//! the pair within a triple and the ties.

use super::*;
use crate::criteria::planar::{triangle_pieces, Corner, Role};
use crate::criteria::Criterion;
use crate::geom::rng::SplitMix64;
use crate::qcp::Family;

/// Gaussian elimination with partial pivoting (the oracle of the closed forms).
fn gauss3(mut m: [[f64; 3]; 3], mut r: [f64; 3]) -> [f64; 3] {
    for c in 0..3 {
        let p = (c..3).max_by(|&a, &b| m[a][c].abs().total_cmp(&m[b][c].abs())).unwrap();
        m.swap(c, p);
        r.swap(c, p);
        for i in c + 1..3 {
            let f = m[i][c] / m[c][c];
            for k in c..3 {
                m[i][k] -= f * m[c][k];
            }
            r[i] -= f * r[c];
        }
    }
    let mut y = [0.0; 3];
    for c in (0..3).rev() {
        y[c] = (r[c] - (c + 1..3).map(|k| m[c][k] * y[k]).sum::<f64>()) / m[c][c];
    }
    y
}

/// The prediction's dual feasibility test, which rejects by the cofactors' signs first, is
/// the test on the weights themselves (nonsingular, none negative), on random triples of
/// gradients (nearly parallel ones among them).
#[test]
fn dual_feasibility_by_signs_is_the_weights_test() {
    let mut rng = SplitMix64(29);
    let (mut yes, mut no) = (0, 0);
    for trial in 0..20_000 {
        let mut g = [[0.0; 2]; 3];
        for v in &mut g {
            *v = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
        }
        if trial % 4 == 0 {
            // Nearly parallel members (singular or nearly so).
            g[2] = [g[0][0] * rng.uniform(-2.0, 2.0), g[0][1] * (1.0 + 1e-15)];
        }
        let want = weights3(&g, [1.0; 3]).is_some_and(|w| !w.iter().any(|&wk| wk < 0.0));
        assert_eq!(Ctx::dual_feasible(&g, [0, 1, 2]), want, "{g:?}");
        if want {
            yes += 1;
        } else {
            no += 1;
        }
    }
    assert!(yes > 2000 && no > 2000, "{yes} feasible, {no} not");
}

/// At the origin, where a warm solve starts, the scans take N = c and D = e: the same
/// families listed as evaluating N and D there, and the same values and gradients, for
/// families sharing denominators by triples and not.
#[test]
fn scans_at_the_origin_match_the_evaluated_ones() {
    let mut rng = SplitMix64(23);
    let lines = [([1.0, 0.0], 1.0)];
    let (mut listed_some, mut listed_not) = (0, 0);
    for trial in 0..400 {
        let triples = trial % 2 == 0;
        let mut fams = Vec::new();
        for _ in 0..6 {
            let (g, e) = ([rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)], rng.uniform(-0.3, 1.0));
            for j in 0..3 {
                let (g, e) = if triples || j == 0 { (g, e) } else { ([rng.uniform(-1.0, 1.0), 0.5], 0.4) };
                fams.push(CircleFamily {
                    s: if j == 0 { rng.uniform(0.0, 2.0) } else { 0.0 },
                    p: [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)],
                    c: rng.uniform(-2.0, 2.0),
                    g,
                    e,
                    guard: 0,
                    pivot: 0,
                });
            }
        }
        let ctx = Ctx::new(&fams, &lines, fams.len(), triples);
        let o = [0.0, 0.0];
        let low = rng.uniform(-2.0, 2.0);
        let (mut fast, mut slow) = ([0u8; SCAN_CHUNK], [0u8; SCAN_CHUNK]);
        let n = ctx.list_above(&o, low, &mut fast);
        let m = ctx.list_above_by(low, &mut slow, |f| f.num(&o), |f| f.den(&o));
        assert_eq!(fast[..n], slow[..m]);
        (listed_some, listed_not) = (listed_some + n, listed_not + fams.len() - n);
        for (i, f) in fams.iter().enumerate() {
            assert_eq!(ctx.value_grad_at(i, &o, None), f.value_grad(&o), "family {i}: {f:?}");
        }
    }
    assert!(listed_some > 1000 && listed_not > 1000, "{listed_some} listed, {listed_not} not");
}

/// The certificate check's value and gradient of a circle family together
/// ([`Family::value_grad`], one division) are its value and gradient (to rounding) inside
/// the domain, and exactly the separate ones outside it (+inf and the gradient formula).
#[test]
fn value_grad_of_the_family_trait_is_value_and_grad() {
    use crate::qcp::Family;
    let mut rng = SplitMix64(17);
    let (mut inside, mut outside) = (0, 0);
    for _ in 0..2000 {
        let f = CircleFamily {
            s: if rng.uniform(0.0, 1.0) < 0.5 { 0.0 } else { rng.uniform(0.0, 2.0) },
            p: [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)],
            c: rng.uniform(-2.0, 2.0),
            g: [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)],
            e: rng.uniform(-0.5, 1.0),
            guard: 0,
            pivot: 0,
        };
        let x = [rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5)];
        let (q, g) = Family::value_grad(&f, &x);
        let (qv, gv) = (f.value(&x), f.grad(&x));
        if f.den(&x) > 0.0 {
            inside += 1;
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + b.abs());
            assert!(close(q, qv) && close(g[0], gv[0]) && close(g[1], gv[1]), "{f:?} at {x:?}");
        } else {
            outside += 1;
            assert!(q == f64::INFINITY && qv == q, "{f:?} at {x:?}");
            assert!(g[0].to_bits() == gv[0].to_bits() && g[1].to_bits() == gv[1].to_bits());
        }
    }
    assert!(inside >= 500 && outside >= 200, "{inside} inside, {outside} outside");
}

/// A warm start's prediction is the basis of the linearised program: on affine families
/// (q = p · x + c, which their linearisation is), from another triple, whose gradients
/// surround the origin or not, it finds the optimum that enumerating every triple finds
/// (each vertex by Gaussian elimination), with its point and level.
#[test]
fn prediction_is_the_basis_of_the_linearised_program() {
    // From hints whose gradients surround the origin (dual feasible bases), and from hints
    // with one negative weight, which the prediction first makes dual feasible.
    for feasible in [true, false] {
        let (made, trials, kept) = predictions_on_affine_programs(feasible, 3);
        assert!(trials >= 300 && made * 10 >= trials * 9, "{made} predictions in {trials} trials");
        // (From the hints with a negative weight, a few are kept as they are: 86 of 1089.)
        assert!((made - kept) * 10 >= trials * 8, "{kept} of {made} predictions kept the hint");
    }
    // From pairs, first completed to a dual feasible triple: 822 of 1089 give a
    // prediction. The other 267 have no completion: no third gradient lies in the cone
    // opposite to the pair's two (narrow when they point alike, as random pairs may; at
    // a pair's optimum they are opposite).
    let (made, trials, kept) = predictions_on_affine_programs(true, 2);
    assert!(trials >= 300 && made * 10 >= trials * 7 && kept == 0, "{made} predictions in {trials} trials");
}

/// [`prediction_is_the_basis_of_the_linearised_program`] on 400 random programs of 8 affine
/// families, from up to three hints each (triples, `n_hint` = 3, dual `feasible` ones or
/// ones with exactly one negative weight; or pairs, `n_hint` = 2, not in the optimal
/// basis): every prediction made is the optimal basis, with its vertex to 1e-12, or the
/// hint itself when no plane lies above its vertex. Returns how many were made, how many
/// tried, and how many kept the hint.
fn predictions_on_affine_programs(feasible: bool, n_hint: usize) -> (usize, usize, usize) {
    let mut rng = SplitMix64(5);
    let (mut made, mut trials, mut kept) = (0, 0, 0);
    let nf = 8;
    let mut triples = vec![];
    for a in 0..nf {
        for b in a + 1..nf {
            for c in b + 1..nf {
                triples.push([a, b, c]);
            }
        }
    }
    for _ in 0..400 {
        let fams: Vec<CircleFamily> = (0..nf)
            .map(|_| {
                let (a, r) = (rng.uniform(0.0, std::f64::consts::TAU), rng.uniform(0.5, 2.0));
                let p = [r * a.cos(), r * a.sin()];
                CircleFamily {
                    s: 0.0,
                    p,
                    c: rng.uniform(0.0, 0.002),
                    g: [0.0; 2],
                    e: 1.0,
                    guard: 0,
                    pivot: 0,
                }
            })
            .collect();
        let lines = [([1.0, 0.0], 1.0), ([-1.0, 0.0], 1.0), ([0.0, 1.0], 1.0), ([0.0, -1.0], 1.0)];
        let ctx = Ctx::new(&fams, &lines, nf, shares_denominators(&fams));
        let vertex =
            |t: [usize; 3]| gauss3(t.map(|i| [fams[i].p[0], fams[i].p[1], -1.0]), t.map(|i| -fams[i].c));
        let negatives = |t: [usize; 3]| {
            weights3(&t.map(|i| fams[i].p), [1.0; 3]).map(|w| w.iter().filter(|&&wk| wk < 0.0).count())
        };
        let surrounds = |t: [usize; 3]| negatives(t) == Some(0);
        let optimal = |t: [usize; 3]| {
            let v = vertex(t);
            surrounds(t) && fams.iter().all(|f| dot(f.p, [v[0], v[1]]) + f.c <= v[2] + 1e-12)
        };
        let Some(best) = triples.iter().copied().find(|&t| optimal(t)) else { continue };
        let start = |t: [usize; 3]| negatives(t) == Some(if feasible { 0 } else { 1 });
        // (Pairs: the first two of triples that share at most one member with the best.)
        let hints = triples.iter().filter(|&&t| {
            if n_hint == 3 {
                t != best && start(t)
            } else {
                t[2] == nf - 1 && !(best.contains(&t[0]) && best.contains(&t[1]))
            }
        });
        for &hint in hints.take(3) {
            trials += 1;
            let Some((mut p, (x, t))) = ctx.predict(&hint[..n_hint], &[0.0, 0.0], PREDICT_BAND, true, None)
            else {
                continue;
            };
            made += 1;
            p.sort();
            if !feasible && p == hint && n_hint == 3 {
                // Kept as it is: no plane lies above its vertex (see `Ctx::predict`).
                let v = vertex(hint);
                assert!(fams.iter().all(|f| dot(f.p, [v[0], v[1]]) + f.c <= v[2] + 1e-9));
                kept += 1;
                continue;
            }
            assert_eq!(p, best, "predicted from {hint:?}");
            let v = vertex(best);
            assert!((x[0] - v[0]).abs() <= 1e-12 && (x[1] - v[1]).abs() <= 1e-12, "{x:?} vs {v:?}");
            assert!((t - v[2]).abs() <= 1e-12, "{t} vs {}", v[2]);
        }
    }
    (made, trials, kept)
}

/// `Ctx::pair_within` drops the member whose barycentric coordinate of the origin in the
/// triangle of the three gradients is the most negative (each coordinate a ratio of signed
/// areas), and returns nothing when the gradients surround the origin.
#[test]
fn pair_within_drops_the_most_negative_member() {
    let mut rng = SplitMix64(11);
    let nf = 5;
    let (mut pairs, mut none) = (0, 0);
    for _ in 0..2000 {
        let fams: Vec<CircleFamily> = (0..nf)
            .map(|_| CircleFamily {
                s: 0.0,
                p: [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)],
                c: 0.0,
                g: [0.0; 2],
                e: 1.0,
                guard: 0,
                pivot: 0,
            })
            .collect();
        let lines = [([1.0, 0.0], 1.0)];
        let ctx = Ctx::new(&fams, &lines, nf, false);
        let p = [0, 2, 4];
        let cross = |u: [f64; 2], v: [f64; 2]| u[0] * v[1] - u[1] * v[0];
        let g = p.map(|i| fams[i].p);
        let total = cross([g[1][0] - g[0][0], g[1][1] - g[0][1]], [g[2][0] - g[0][0], g[2][1] - g[0][1]]);
        if total.abs() < 1e-3 {
            continue;
        }
        // The origin's barycentric coordinates: the area of the origin with the other two
        // gradients over the whole.
        let bary = [0, 1, 2].map(|k| cross(g[(k + 1) % 3], g[(k + 2) % 3]) / total);
        let got = ctx.pair_within(&p, &[0.3, -0.2]);
        let k = (0..3).min_by(|&a, &b| bary[a].total_cmp(&bary[b])).unwrap();
        if bary[k] >= -1e-9 {
            assert!(bary[k] < 1e-9 || got.is_none(), "{bary:?}: {got:?}");
            none += got.is_none() as usize;
            continue;
        }
        let mut want = [p[(k + 1) % 3], p[(k + 2) % 3]];
        want.sort();
        assert_eq!(got, Some(want), "{bary:?}");
        pairs += 1;
    }
    assert!(pairs > 500 && none > 100, "{pairs} pairs, {none} without");
}

/// `weights3` and `Ctx::newton_step` solve their 3 × 3 systems (checked against Gaussian
/// elimination) and refuse singular ones.
#[test]
fn closed_form_small_solves_match_elimination() {
    let mut rng = SplitMix64(5);
    let mut u = || rng.uniform(-1.0, 1.0);
    for _ in 0..2000 {
        let v = [[u(), u()], [u(), u()], [u(), u()]];
        for f in [[1.0, 1.0, 1.0], [1.0, 1.0, 0.0], [1.0, 0.0, 0.0]] {
            let m = [[v[0][0], v[1][0], v[2][0]], [v[0][1], v[1][1], v[2][1]], f];
            let want = gauss3(m, [0.0, 0.0, 1.0]);
            let Some(w) = weights3(&v, f) else { continue };
            let scale = want.iter().fold(1.0f64, |a, &b| a.max(b.abs()));
            for k in 0..3 {
                assert!((w[k] - want[k]).abs() <= 1e-9 * scale, "{w:?} vs {want:?}");
            }
        }
        let r = [u(), u(), u()];
        let jac = [[v[0][0], v[0][1], -1.0], [v[1][0], v[1][1], -1.0], [v[2][0], v[2][1], -1.0]];
        let want = gauss3(jac, r);
        let step = Ctx::newton_step(&r, &v).expect("a random matrix is regular");
        let scale = want.iter().fold(1.0f64, |a, &b| a.max(b.abs()));
        for k in 0..3 {
            assert!((step[k] - want[k]).abs() <= 1e-8 * scale, "{step:?} vs {want:?}");
        }
    }
    // Singular: two equal gradients, or gradients on a line through the origin.
    let g = [[1.0, 2.0], [1.0, 2.0], [0.5, -1.0]];
    assert!(Ctx::newton_step(&[1.0, 0.0, 0.0], &g).is_none());
    assert!(weights3(&[[1.0, 0.0], [2.0, 0.0], [-1.0, 0.0]], [1.0, 1.0, 1.0]).is_none());
}

/// The two angles at a link vertex A of triangles (x, P, A) and (x, A, Q) tie on their
/// bisector at A: `tie` finds A, the level, and the line, on which both pieces equal it.
/// The tie keys the star builders give halfplane families never hide a tie: on random
/// stars, a pair of halfplane families ties numerically exactly when `Ctx::tie` (which
/// skips pairs with different keys) finds it, for every angle criterion.
#[test]
fn tie_keys_never_hide_a_tie() {
    use crate::criteria::{star_circles_into, Spec, StarProgram};
    use crate::mesh::{BuildOptions, CellKind, Mesh};
    let mut rng = SplitMix64(17);
    let (mut ties, mut skipped) = (0, 0);
    let (mut prog, mut fams) = (StarProgram::default(), Vec::new());
    for round in 0..200 {
        let k = 4 + round % 8;
        let mut c = vec![rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2)];
        for i in 0..k {
            let (a, r) = (
                (i as f64 + rng.uniform(-0.3, 0.3)) * std::f64::consts::TAU / k as f64,
                rng.uniform(0.6, 1.4),
            );
            c.extend_from_slice(&[r * a.cos(), r * a.sin()]);
        }
        let t: Vec<i64> = (0..k).flat_map(|i| [0, 1 + i as i64, 1 + ((i + 1) % k) as i64]).collect();
        let Ok((m, _)) = Mesh::build(2, c, &[(CellKind::Triangle, &t)], &BuildOptions::default()) else {
            continue;
        };
        for name in ["min-angle", "max-external-angle"] {
            let spec = Spec::parse(&[(name.into(), 1.0)], &m).unwrap();
            assert!(star_circles_into(&m, 0, &spec, &mut prog, &mut fams).unwrap());
            let lines: Vec<([f64; 2], f64)> = prog.kernel.iter().map(|h| (h.a, h.b)).collect();
            let ctx = Ctx::new(&fams, &lines, fams.len(), shares_denominators(&fams));
            for i in 0..fams.len() {
                for j in i + 1..fams.len() {
                    let (f, h) = (&fams[i], &fams[j]);
                    if f.s != 0.0 || h.s != 0.0 {
                        continue;
                    }
                    assert!(f.pivot != 0 && h.pivot != 0, "a fixed-vertex angle names its vertex");
                    let numeric = Ctx::tie_of_halfplanes(f, h).is_some();
                    assert_eq!(ctx.tie(i, j).is_some(), numeric, "{name}: families {i} and {j}");
                    ties += numeric as usize;
                    skipped += (f.pivot != h.pivot) as usize;
                }
            }
        }
    }
    assert!(ties > 200 && skipped > 10 * ties, "{ties} ties, {skipped} pairs skipped");
}

#[test]
fn tie_of_two_angles_at_one_link_vertex() {
    for (p, a, q) in [
        ([1.0, -0.2], [0.3, 0.9], [-0.8, 0.1]),
        ([0.9, 0.4], [-0.1, 1.2], [-1.1, 0.3]),
        ([1.3, 0.0], [0.6, 0.7], [-0.5, 0.9]),
    ] {
        let mut pieces = Vec::new();
        triangle_pieces(Criterion::MinAngle, p, a, 1.0, 1.0, 0, &mut pieces);
        let first = pieces.iter().find(|x| x.role == Role::Angle(Corner::B)).copied().unwrap();
        pieces.clear();
        triangle_pieces(Criterion::MinAngle, a, q, 1.0, 1.0, 1, &mut pieces);
        let second = pieces.iter().find(|x| x.role == Role::Angle(Corner::A)).copied().unwrap();
        let fams = [first.circle(0).unwrap(), second.circle(1).unwrap()];
        let lines = [([1.0, 0.0], 64.0)];
        let ctx = Ctx::new(&fams, &lines, 2, shares_denominators(&fams));
        let (t, pivot, u) = ctx.tie(0, 1).expect("a tie");
        assert!((pivot[0] - a[0]).abs() < 1e-12 && (pivot[1] - a[1]).abs() < 1e-12, "{pivot:?}");
        // Points of the tie line on the star's side of A (towards x = 0).
        let tau = -(dot(a, u)).signum() * 0.3;
        let y = [a[0] + tau * u[0], a[1] + tau * u[1]];
        for piece in [&first, &second] {
            assert!((piece.value(&y) - t).abs() < 1e-9 * (1.0 + t.abs()), "{} vs {t}", piece.value(&y));
        }
        // Off the line one of the two is worse than t.
        let off = [y[0] - 0.01 * u[1], y[1] + 0.01 * u[0]];
        assert!(first.value(&off).max(second.value(&off)) > t);
    }
    // Two angles at different link vertices do not tie.
    let mut pieces = Vec::new();
    triangle_pieces(Criterion::MinAngle, [1.0, -0.2], [0.3, 0.9], 1.0, 1.0, 0, &mut pieces);
    let fams: Vec<CircleFamily> = pieces.iter().skip(1).map(|x| x.circle(0).unwrap()).collect();
    let lines = [([1.0, 0.0], 64.0)];
    let ctx = Ctx::new(&fams, &lines, 2, shares_denominators(&fams));
    assert!(ctx.tie(0, 1).is_none());
}
