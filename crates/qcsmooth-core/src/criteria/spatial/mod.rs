//! Criteria of tetrahedra and d-simplices (paper, sections 5 and 6): the program of one free
//! vertex of a simplex mesh in R^d.
//!
//! For a free vertex v, every simplex of its star is (x, f_1, …, f_d) with x the moving
//! vertex and f_i fixed. d! times its volume, F(x) = det[f_1 − x, …, f_d − x] (with the sign of
//! the cell's orientation), is affine in x, so every criterion below has sublevel sets
//! {badness ≤ t} that are convex — the program "minimise t subject to w_i q_i(x) ≤ t, x in
//! the kernel" is quasi-convex and LP-type of combinatorial dimension d+1 (Lemma 2). The
//! kernel of the star is the intersection of the halfspaces {F(x) > 0}, one per simplex,
//! shrunk by the strict margin of the plane ([`crate::criteria::KERNEL_MARGIN`]).
//!
//! # Badness and normalisation
//!
//! As in the plane, every criterion is a badness (smaller is better). Shape criteria equal 1
//! on the regular simplex; size criteria equal 1 on the regular simplex whose side is the
//! cell's frozen reference length h_c ([`crate::criteria::Spec::cell_scale`]): V_h, A_h (facet
//! measure), H_h (altitude) and R_h (circumradius) of [`mod@reference`]. The pieces and the
//! geometry of their sublevel sets (x moving, f fixed):
//!
//! | criterion | pieces of one simplex | sublevel sets |
//! |---|---|---|
//! | `min-volume` | V_h / V | halfspaces parallel to the fixed facet |
//! | `max-volume` | V / V_h | halfspaces parallel to the fixed facet |
//! | `min-altitude` | H_h / altitude, every vertex | at x: a halfspace; at f_j: a wedge of two halfspaces through the facet's d−1 fixed points (the facet measure is a norm, the volume affine) |
//! | `max-external-altitude` | altitude from x / H_h | halfspaces parallel to the fixed facet |
//! | `max-edge` | \|x − f_j\| / h_c | balls about the fixed vertices |
//! | `max-face-area` | \|facet through x\| / A_h | cylinders about the lines of the fixed edges (3D); a ball times the affine hull of the facet's fixed points (d dimensions) |
//! | `max-total-edge-length` | Σ edges / (E h_c) | a sum of distances: convex |
//! | `max-total-face-area` | Σ facets / ((d+1) A_h) | a sum of norms: convex |
//! | `max-containing-radius` | R / R_h, R of the smallest containing ball | the Minkowski sum of a ball and the intersection of the balls about the fixed vertices: in 3D 2^3 − 1 patches of spheres and tori |
//! | `min-external-dihedral` | cot θ / cot θ_reg at each ridge of the fixed facet | halfspaces through the ridge (linear-fractional) |
//! | `max-external-dihedral` | 2 − cot θ / cot θ_reg at the same ridges | halfspaces through the ridge |
//! | `min-solid-angle` (3D) | cot(Ω/2) / cot(Ω_reg/2), every vertex | at x: convex by Theorem 4; at f_j: circular cones about an axis through f_j (section 6) |
//! | `min-interior-solid-angle` (3D–5D) | the same at x only in 3D; Ω_reg / Ω beyond (Ω by quadrature, `quality::solid_angle`) | convex by Theorem 4 |
//! | `min-mean-ratio` | (V_reg(l_rms) / V)^(2/d) | {c Σl² ≤ t V^(2/d)}: a convex quadratic below a concave function |
//! | `min-volume-length` | V_reg(l_rms) / V | {c (Σl²)^(d/2) ≤ t V}: a convex function below an affine one |
//!
//! Quasi-convexity of the mean ratio (beyond the paper): the volume V is affine in x and the
//! sum of squared edges S(x) a convex quadratic, so for t > 0 the set {S(x) ≤ k t V(x)^(2/d)}
//! is {S(x) − k t V(x)^(2/d) ≤ 0}, a convex function (a convex one plus a positive multiple of
//! the convex −V^(2/d)) below zero, hence convex; the volume-length ratio by the same argument
//! with (S/E)^(d/2), convex as the power ≥ 1 of a nonnegative convex function, below the affine
//! k t V. The tests sample every criterion's regions for convexity.
//!
//! # External criteria and the mesh-level badness
//!
//! A cell's badness at the mesh level ([`simplex_badness`], what acceptance and reports use)
//! is a function of the cell alone, so that "the star's worst never rises" implies "the
//! mesh's worst never rises". For the criteria defined relative to the moving vertex
//! (`max-external-altitude`, the external dihedrals, `min-interior-solid-angle`) the
//! mesh-level badness takes every vertex's or ridge's value (all altitudes, all dihedral
//! angles, all solid angles): the program optimises the quasi-convex external pieces, and a
//! move is accepted only if the full measure of the star does not get worse.

pub mod local;
pub mod pieces;
pub mod place;
pub mod program;
pub mod quotient;
pub mod slide;

pub use pieces::{SpatialPiece, SpatialRole};
pub use place::{
    place_simplex_vertex, place_simplex_vertex_hinted, place_simplex_vertex_in, SpatialPlacement,
    SpatialWorkspace,
};
pub use program::{simplex_star_program, SimplexProgram};

use super::{Criterion, Spec};
use crate::mesh::Mesh;
use crate::quality::simplex as sx;

/// Largest simplex dimension the criteria are written for (fixed-size storage).
pub const MAX_SIMPLEX_DIM: usize = 6;

/// Reference quantities of the regular simplex of unit side.
pub mod reference {
    use crate::quality::simplex::regular_volume;

    /// tan of the regular tetrahedron's dihedral angle arccos(1/3): 2√2.
    pub const TAN_DIHEDRAL_3: f64 = 2.0 * std::f64::consts::SQRT_2;
    /// tan of half the regular tetrahedron's solid angle arccos(23/27): √2 / 5.
    pub const TAN_HALF_SOLID_3: f64 = std::f64::consts::SQRT_2 / 5.0;

    /// Volume of the regular d-simplex of unit side.
    pub fn volume(d: usize) -> f64 {
        regular_volume(d)
    }
    /// Its altitude, sqrt((d+1) / (2d)).
    pub fn altitude(d: usize) -> f64 {
        (((d + 1) as f64) / (2.0 * d as f64)).sqrt()
    }
    /// Its circumradius, sqrt(d / (2 (d+1))).
    pub fn circumradius(d: usize) -> f64 {
        ((d as f64) / (2.0 * (d + 1) as f64)).sqrt()
    }
    /// Its solid angle at a vertex (in (hyper)steradians: the measure of the vertex cone's
    /// trace on the unit sphere; arccos(23/27) in 3D).
    pub fn solid_angle(d: usize) -> f64 {
        crate::quality::solid_angle::regular_fraction(d) * crate::quality::solid_angle::sphere_measure(d)
    }
    /// Cotangent of its dihedral angle arccos(1/d): 1 / sqrt(d² − 1).
    pub fn cot_dihedral(d: usize) -> f64 {
        1.0 / ((d * d - 1) as f64).sqrt()
    }
    /// Sine of its dihedral angle: sqrt(d² − 1) / d.
    pub fn sin_dihedral(d: usize) -> f64 {
        ((d * d - 1) as f64).sqrt() / d as f64
    }
}

/// The unweighted badness of criterion `crit` on the positively oriented simplex `p` (D+1
/// vertices) with reference length `hc` (see the module docs; external criteria take every
/// vertex's or ridge's value).
pub fn simplex_badness<const D: usize>(crit: Criterion, p: &[[f64; D]], hc: f64) -> f64 {
    use Criterion as C;
    let d = D as i32;
    let n = D + 1;
    let vol = || sx::signed_volume(p);
    let facets = || (0..n).map(|i| sx::facet_measure(p, i));
    let a_h = reference::volume(D - 1) * hc.powi(d - 1);
    let pairs = || (0..n).flat_map(move |i| (i + 1..n).map(move |j| (i, j)));
    match crit {
        C::MinVolume => reference::volume(D) * hc.powi(d) / vol(),
        C::MaxVolume => vol() / (reference::volume(D) * hc.powi(d)),
        C::MinAltitude => {
            let fmax = facets().fold(0.0, f64::max);
            reference::altitude(D) * hc * fmax / (D as f64 * vol())
        }
        C::MaxExternalAltitude => {
            let fmin = facets().fold(f64::INFINITY, f64::min);
            D as f64 * vol() / fmin / (reference::altitude(D) * hc)
        }
        C::MaxEdge => pairs().map(|(i, j)| crate::geom::dist(p[i], p[j])).fold(0.0, f64::max) / hc,
        // `min-total-edge-length` per cell (it places by the vertex's sum, see
        // [`crate::criteria::weber`]): the same sum over the regular simplex's.
        C::MaxTotalEdgeLength | C::MinTotalEdgeLength => {
            let s: f64 = pairs().map(|(i, j)| crate::geom::dist(p[i], p[j])).sum();
            s / ((D * (D + 1) / 2) as f64 * hc)
        }
        C::MaxFaceArea => facets().fold(0.0, f64::max) / a_h,
        C::MaxTotalFaceArea => facets().sum::<f64>() / (n as f64 * a_h),
        C::MaxContainingRadius => sx::containing_radius(p) / (reference::circumradius(D) * hc),
        C::MinExternalDihedral => {
            let c = pairs().map(|(i, j)| sx::dihedral_cot(p, i, j)).fold(f64::NEG_INFINITY, f64::max);
            c / reference::cot_dihedral(D)
        }
        C::MaxExternalDihedral => {
            let c = pairs().map(|(i, j)| sx::dihedral_cot(p, i, j)).fold(f64::INFINITY, f64::min);
            2.0 - c / reference::cot_dihedral(D)
        }
        C::MinInteriorSolidAngle if D > 3 => {
            // Every vertex (the external rule of the module docs): Ω_reg / Ω.
            let reg = crate::quality::solid_angle::regular_fraction(D);
            (0..n)
                .map(|i| reg / crate::quality::solid_angle::simplex_vertex_fraction(p, i))
                .fold(f64::NEG_INFINITY, f64::max)
        }
        C::MinSolidAngle | C::MinInteriorSolidAngle => {
            // 3D (see `Criterion::applies_to_dim`): cot(Ω/2) = den / 6V.
            let mut q = [[0.0; 3]; 4];
            for (i, qi) in q.iter_mut().enumerate() {
                qi.copy_from_slice(&p[i][..3]);
            }
            (0..4)
                .map(|i| {
                    let (num, den) = sx::solid_angle_parts_3(&q, i);
                    reference::TAN_HALF_SOLID_3 * den / num
                })
                .fold(f64::NEG_INFINITY, f64::max)
        }
        C::MinMeanRatio => 1.0 / sx::mean_ratio(p),
        C::MinVolumeLength => 1.0 / sx::volume_length(p),
        // Local spatial criteria (see `local`): closed forms from `quality`, independent of
        // the pieces.
        C::MinDihedral | C::MaxDihedral | C::MinSineDihedral | C::MinRadiusRatio => {
            local::cell_badness(crit, p)
        }
        // Planar criteria never reach a simplex mesh (`Spec::parse` refuses them).
        _ => f64::NAN,
    }
}

/// The weighted badness of a spec on the simplex `p` of cell `c` (max over its terms); the
/// caller has decided with exact predicates that `p` is valid.
pub fn spec_simplex_badness<const D: usize>(spec: &Spec, c: usize, p: &[[f64; D]]) -> f64 {
    let hc = spec.cell_scale(c);
    spec.terms().iter().map(|&(k, w)| w * simplex_badness(k, p, hc)).fold(f64::NEG_INFINITY, f64::max)
}

/// The nodes of cell `c` of a simplex mesh of dimension D, with vertex `v` at `x` when given.
pub fn cell_nodes<const D: usize>(mesh: &Mesh, c: usize, moved: Option<(usize, [f64; D])>) -> [[f64; D]; 8] {
    let mut p = [[0.0; D]; 8];
    for (k, &u) in mesh.cell(c).iter().enumerate() {
        p[k] = match moved {
            Some((v, x)) if u as usize == v => x,
            _ => mesh.point(u as usize),
        };
    }
    p
}

/// Badness of cell `c` of a simplex mesh (D = mesh dimension), with vertex `v` at `x` when
/// given; +inf when exact predicates say the cell would not be valid.
pub fn simplex_cell_badness<const D: usize>(
    mesh: &Mesh,
    c: usize,
    spec: &Spec,
    moved: Option<(usize, [f64; D])>,
) -> f64 {
    if D == 3 {
        if let Some((crit @ (Criterion::MinMeanRatio | Criterion::MinVolumeLength), w)) = spec.single() {
            return tet_shape_badness(mesh, c, crit, w, moved.map(|(v, x)| (v, [x[0], x[1], x[2]])));
        }
    }
    general_cell_badness(mesh, c, spec, moved)
}

/// [`simplex_cell_badness`] for any spec and dimension.
fn general_cell_badness<const D: usize>(
    mesh: &Mesh,
    c: usize,
    spec: &Spec,
    moved: Option<(usize, [f64; D])>,
) -> f64 {
    let p = cell_nodes::<D>(mesh, c, moved);
    if !simplex_valid(&p[..D + 1]) {
        return f64::INFINITY;
    }
    let b = spec_simplex_badness(spec, c, &p[..D + 1]);
    if b.is_nan() {
        f64::INFINITY
    } else {
        b
    }
}

/// [`simplex_cell_badness`] of a tetrahedron under `min-mean-ratio` or `min-volume-length`
/// alone, the sweeps' usual case: the same arithmetic (the same value, bit for bit) without
/// the general path's gathering into an 8-node array and its dispatch over the spec's terms.
#[inline]
fn tet_shape_badness(
    mesh: &Mesh,
    c: usize,
    crit: Criterion,
    w: f64,
    moved: Option<(usize, [f64; 3])>,
) -> f64 {
    let cell = mesh.cell(c);
    let mut q = [[0.0; 3]; 4];
    for (qk, &u) in q.iter_mut().zip(cell) {
        *qk = match moved {
            Some((v, x)) if u as usize == v => x,
            _ => mesh.point(u as usize),
        };
    }
    if crate::geom::orient3d(q[0], q[1], q[2], q[3]) != crate::geom::Sign::Positive {
        return f64::INFINITY;
    }
    let b =
        if crit == Criterion::MinMeanRatio { 1.0 / sx::mean_ratio(&q) } else { 1.0 / sx::volume_length(&q) };
    // (the general path's max over the terms, from −inf: NaN there becomes −inf)
    let b = f64::NEG_INFINITY.max(w * b);
    if b.is_nan() {
        f64::INFINITY
    } else {
        b
    }
}

/// Whether the simplex `p` is positively oriented, by exact predicates.
pub fn simplex_valid<const D: usize>(p: &[[f64; D]]) -> bool {
    use crate::geom::Sign;
    match D {
        3 => {
            let q = |i: usize| [p[i][0], p[i][1], p[i][2]];
            crate::geom::orient3d(q(0), q(1), q(2), q(3)) == Sign::Positive
        }
        _ => crate::geom::orient_nd(p) == Sign::Positive,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::SplitMix64;
    use crate::mesh::generate::perturbed_cube;

    /// The tetrahedral shape path gives the general path's badness bit for bit: every cell,
    /// as it stands and with one of its vertices moved (to points that keep it valid, flatten
    /// it or invert it), weights 1 and 0.7.
    #[test]
    fn tet_shape_badness_is_the_general_badness() {
        let mesh = perturbed_cube(343, 0.3, 3);
        let mut rng = SplitMix64(17);
        for name in ["min-mean-ratio", "min-volume-length"] {
            for w in [1.0, 0.7] {
                let spec = Spec::parse(&[(name.to_string(), w)], &mesh).unwrap();
                for c in 0..mesh.n_cells() {
                    let cell = mesh.cell(c);
                    let v = cell[(rng.next_u64() % 4) as usize] as usize;
                    let x: [f64; 3] = mesh.point(v);
                    let far = |rng: &mut SplitMix64| (rng.next_u64() % 2001) as f64 / 1000.0 - 1.0;
                    let others: Vec<[f64; 3]> =
                        cell.iter().filter(|&&u| u as usize != v).map(|&u| mesh.point(u as usize)).collect();
                    let mid = [0, 1, 2].map(|k| (others[0][k] + others[1][k] + others[2][k]) / 3.0);
                    for moved in [
                        None,
                        Some((v, x)),
                        Some((v, [x[0] + 0.1 * far(&mut rng), x[1] + 0.1 * far(&mut rng), x[2]])),
                        Some((v, [far(&mut rng), far(&mut rng), far(&mut rng)])),
                        Some((v, mid)),
                    ] {
                        let fast = simplex_cell_badness::<3>(&mesh, c, &spec, moved);
                        let general = general_cell_badness::<3>(&mesh, c, &spec, moved);
                        assert_eq!(
                            fast.to_bits(),
                            general.to_bits(),
                            "{name} w {w} cell {c} moved {moved:?}"
                        );
                    }
                }
            }
        }
    }
}
