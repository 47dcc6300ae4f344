//! Element quality measures (what an element *is*): one module per element kind.
//!
//! The per-kind modules ([`triangle`], [`quad`], [`tetra`]) are pure floating-point functions on
//! coordinates, plus a checked `measures` function per kind that first decides validity with the
//! exact orientation predicates of [`crate::mesh::validity`] and returns every measure, or
//! [`InvalidElement`]. The measures follow the quality criteria of the paper (sections 3 to 6).
//!
//! This module names the scalar per-element measures ([`Measure`]) used by quality reports and by
//! the acceptance test of smart Laplacian smoothing, and evaluates them on mesh cells:
//! [`cell_measure`], [`cell_measure_moved`] (the allocation-free hot path: the cell as if one of
//! its vertices stood elsewhere), [`mesh_measure`], and [`score`] to compare values of any
//! measure on a "higher is better" scale.
//!
//! Units: angles in degrees, solid angles in steradians, lengths, areas and volumes in the
//! mesh's units, ratios unitless. An inverted or degenerate cell has no quality: it is reported
//! as `NaN` (never as a number that merely looks bad), and [`score`] maps it to `-inf`.

pub mod quad;
pub mod simplex;
pub mod solid_angle;
pub mod tetra;
pub mod triangle;

use crate::mesh::{CellKind, Mesh, Validity};
use rayon::prelude::*;

/// Why an element has no measures: the exact predicates found it not valid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum InvalidElement {
    /// Zero area or volume, or (quads) a straight corner.
    #[error("degenerate element (zero area or volume, or a straight quad corner)")]
    Degenerate,
    /// Negatively oriented, or (quads) not convex.
    #[error("inverted element (negatively oriented, or a non-convex quad)")]
    Inverted,
}

impl InvalidElement {
    /// `Ok` for [`Validity::Valid`], the matching error otherwise.
    #[inline]
    pub fn check(v: Validity) -> Result<(), InvalidElement> {
        match v {
            Validity::Valid => Ok(()),
            Validity::Degenerate => Err(InvalidElement::Degenerate),
            Validity::Inverted => Err(InvalidElement::Inverted),
        }
    }
}

/// A named scalar per-element measure.
///
/// Names are kebab case ([`Measure::name`]); each measure applies to some cell kinds only
/// ([`Measure::applies_to`]). Definitions are in the per-kind modules.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Measure {
    /// Smallest interior angle, degrees (triangle, quad).
    MinAngle,
    /// Largest interior angle, degrees (triangle, quad).
    MaxAngle,
    /// Area (triangle, quad).
    Area,
    /// Volume (tetra).
    Volume,
    /// Shortest edge (all kinds).
    MinEdge,
    /// Longest edge (all kinds).
    MaxEdge,
    /// Longest over shortest edge (all kinds).
    EdgeRatio,
    /// Shortest altitude (triangle, tetra).
    MinAltitude,
    /// Longest edge over shortest altitude (triangle, tetra).
    AspectRatio,
    /// Sum of the edge lengths (triangle, quad).
    Perimeter,
    /// Circumradius (triangle, tetra).
    Circumradius,
    /// Radius of the smallest containing circle or sphere (all kinds).
    ContainingRadius,
    /// Inradius (triangle, tetra).
    Inradius,
    /// 2r/R for triangles, 3r/R for tetrahedra: 1 when regular (triangle, tetra).
    RadiusRatio,
    /// Bank-Smith quality 4 sqrt(3) A / sum of squared edges (triangle).
    BankSmith,
    /// Smallest vertex to non-incident edge-line distance (quad).
    Width,
    /// Longest edge or diagonal (quad).
    Diameter,
    /// Smallest dihedral angle, degrees (tetra).
    MinDihedral,
    /// Largest dihedral angle, degrees (tetra).
    MaxDihedral,
    /// Smallest vertex solid angle, steradians (tetra).
    MinSolidAngle,
    /// Largest vertex solid angle, steradians (tetra).
    MaxSolidAngle,
    /// Smallest face area (tetra).
    MinFaceArea,
    /// Largest face area (tetra).
    MaxFaceArea,
    /// Mean ratio 12 (3V)^(2/3) / sum of squared edges, 1 when regular (tetra).
    MeanRatio,
}

/// Static description of a measure: name, unit, direction, kinds (tri, quad, tet, d-simplex
/// with d >= 4), text.
struct Info {
    name: &'static str,
    unit: &'static str,
    higher: bool,
    kinds: [bool; 4],
    text: &'static str,
}

const fn info(
    name: &'static str,
    unit: &'static str,
    higher: bool,
    kinds: [bool; 4],
    text: &'static str,
) -> Info {
    Info { name, unit, higher, kinds, text }
}

const TRI: [bool; 4] = [true, false, false, false];
const QUAD: [bool; 4] = [false, true, false, false];
const TET: [bool; 4] = [false, false, true, false];
const PLANAR: [bool; 4] = [true, true, false, false];
const SIMPLEX: [bool; 4] = [true, false, true, false];
const ALL_KINDS: [bool; 4] = [true, true, true, true];
/// Measures of simplices in any dimension (see [`simplex::measure`]).
const SIMPLEX_ANY: [bool; 4] = [true, false, true, true];
const TET_AND_UP: [bool; 4] = [false, false, true, true];

/// Indexed by `Measure as usize`.
const INFO: [Info; 24] = [
    info("min-angle", "deg", true, PLANAR, "smallest interior angle"),
    info("max-angle", "deg", false, PLANAR, "largest interior angle"),
    info("area", "area", true, PLANAR, "element area"),
    info("volume", "volume", true, TET_AND_UP, "element volume"),
    info("min-edge", "length", true, ALL_KINDS, "shortest edge"),
    info("max-edge", "length", false, ALL_KINDS, "longest edge"),
    info("edge-ratio", "", false, ALL_KINDS, "longest edge over shortest edge"),
    info("min-altitude", "length", true, SIMPLEX_ANY, "shortest altitude (vertex to opposite facet)"),
    info("aspect-ratio", "", false, SIMPLEX, "longest edge over shortest altitude"),
    info("perimeter", "length", false, PLANAR, "sum of the edge lengths"),
    info("circumradius", "length", false, SIMPLEX, "radius of the circumscribed circle or sphere"),
    info(
        "containing-radius",
        "length",
        false,
        ALL_KINDS,
        "radius of the smallest containing circle or sphere",
    ),
    info("inradius", "length", true, SIMPLEX, "radius of the inscribed circle or sphere"),
    info("radius-ratio", "", true, SIMPLEX, "2r/R (triangle) or 3r/R (tetra): 1 when regular"),
    info("bank-smith", "", true, TRI, "4 sqrt(3) area / sum of squared edges (1 when equilateral)"),
    info("width", "length", true, QUAD, "smallest distance from a vertex to a non-incident edge line"),
    info("diameter", "length", false, QUAD, "longest edge or diagonal"),
    info("min-dihedral", "deg", true, TET_AND_UP, "smallest dihedral angle"),
    info("max-dihedral", "deg", false, TET_AND_UP, "largest dihedral angle"),
    info("min-solid-angle", "sr", true, TET, "smallest vertex solid angle"),
    info("max-solid-angle", "sr", false, TET, "largest vertex solid angle"),
    info("min-face-area", "area", true, TET_AND_UP, "smallest face area"),
    info("max-face-area", "area", false, TET_AND_UP, "largest face area"),
    info("mean-ratio", "", true, TET_AND_UP, "12 (3 volume)^(2/3) / sum of squared edges (1 when regular)"),
];

const ALL: [Measure; 24] = [
    Measure::MinAngle,
    Measure::MaxAngle,
    Measure::Area,
    Measure::Volume,
    Measure::MinEdge,
    Measure::MaxEdge,
    Measure::EdgeRatio,
    Measure::MinAltitude,
    Measure::AspectRatio,
    Measure::Perimeter,
    Measure::Circumradius,
    Measure::ContainingRadius,
    Measure::Inradius,
    Measure::RadiusRatio,
    Measure::BankSmith,
    Measure::Width,
    Measure::Diameter,
    Measure::MinDihedral,
    Measure::MaxDihedral,
    Measure::MinSolidAngle,
    Measure::MaxSolidAngle,
    Measure::MinFaceArea,
    Measure::MaxFaceArea,
    Measure::MeanRatio,
];

impl Measure {
    #[inline]
    fn info(self) -> &'static Info {
        &INFO[self as usize]
    }
    /// User-facing kebab-case name, e.g. `"min-angle"`.
    pub fn name(self) -> &'static str {
        self.info().name
    }
    /// Parses a name as given by [`Measure::name`] (ASCII case and `_` for `-` are tolerated).
    pub fn from_name(s: &str) -> Option<Measure> {
        let s = s.trim();
        ALL.iter().copied().find(|m| {
            let n = m.name();
            n.len() == s.len()
                && n.bytes().zip(s.bytes()).all(|(a, b)| {
                    let b = b.to_ascii_lowercase();
                    a == b || (a == b'-' && b == b'_')
                })
        })
    }
    /// Every measure, in declaration order.
    pub fn all() -> &'static [Measure] {
        &ALL
    }
    /// Whether the measure is defined for cells of `kind`.
    pub fn applies_to(self, kind: CellKind) -> bool {
        let k = match kind {
            CellKind::Triangle => 0,
            CellKind::Quad => 1,
            CellKind::Tetra => 2,
            CellKind::Simplex4 | CellKind::Simplex5 | CellKind::Simplex6 => 3,
        };
        self.info().kinds[k]
    }
    /// Whether larger values mean better elements (e.g. min-angle), or smaller (e.g. max-angle).
    pub fn higher_is_better(self) -> bool {
        self.info().higher
    }
    /// Unit: `"deg"`, `"sr"`, `"length"`, `"area"`, `"volume"`, or `""` for ratios.
    pub fn unit(self) -> &'static str {
        self.info().unit
    }
    /// One-line description.
    pub fn description(self) -> &'static str {
        self.info().text
    }
    /// The default measure of a mesh of dimension `dim`: min-angle in the plane, min-dihedral in
    /// space (`dim >= 3`).
    pub fn default_for_dim(dim: usize) -> Measure {
        if dim >= 3 {
            Measure::MinDihedral
        } else {
            Measure::MinAngle
        }
    }
}

impl std::fmt::Display for Measure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Evaluates `m` on a cell given a point getter (local node index -> coordinates).
#[inline]
fn eval_with<F2, F3>(kind: CellKind, m: Measure, p2: F2, p3: F3) -> Option<f64>
where
    F2: Fn(usize) -> [f64; 2],
    F3: Fn(usize) -> [f64; 3],
{
    if !m.applies_to(kind) {
        return None;
    }
    match kind {
        CellKind::Triangle => triangle::measure(&[p2(0), p2(1), p2(2)], m),
        CellKind::Quad => quad::measure(&[p2(0), p2(1), p2(2), p2(3)], m),
        CellKind::Tetra => tetra::measure(&[p3(0), p3(1), p3(2), p3(3)], m),
        // Simplices of dimension 4 and more are measured by `simplex_cell_measure`.
        _ => None,
    }
}

/// Measure `m` of the simplex cell `c` of a mesh of dimension D, with vertex `v` at `x` when
/// given (`None` when `m` does not apply, `Some(NaN)` for an invalid cell).
fn simplex_cell_measure<const D: usize>(
    mesh: &Mesh,
    c: usize,
    moved: Option<(usize, &[f64])>,
    m: Measure,
) -> Option<f64> {
    if !m.applies_to(mesh.kind(c)) {
        return None;
    }
    let mut p = [[0.0; D]; 8];
    for (k, &u) in mesh.cell(c).iter().enumerate() {
        p[k] = match moved {
            Some((v, x)) if u as usize == v => {
                let mut q = [0.0; D];
                q.copy_from_slice(&x[..D]);
                q
            }
            _ => mesh.point(u as usize),
        };
    }
    simplex::measure(&p[..D + 1], m)
}

/// [`simplex_cell_measure`] for the mesh's dimension, or `None` when `c` is not a simplex of
/// dimension 4 or more.
fn high_simplex_measure(
    mesh: &Mesh,
    c: usize,
    moved: Option<(usize, &[f64])>,
    m: Measure,
) -> Option<Option<f64>> {
    Some(match mesh.kind(c) {
        CellKind::Simplex4 => simplex_cell_measure::<4>(mesh, c, moved, m),
        CellKind::Simplex5 => simplex_cell_measure::<5>(mesh, c, moved, m),
        CellKind::Simplex6 => simplex_cell_measure::<6>(mesh, c, moved, m),
        _ => return None,
    })
}

/// Measure `m` of cell `c`: `None` when `m` does not apply to the cell's kind, `Some(NaN)` when
/// the cell is inverted or degenerate at the current coordinates (exact predicates).
pub fn cell_measure(mesh: &Mesh, c: usize, m: Measure) -> Option<f64> {
    if mesh.dim() > 3 {
        return high_simplex_measure(mesh, c, None, m).flatten();
    }
    let n = mesh.cell(c);
    let co = mesh.coords();
    eval_with(
        mesh.kind(c),
        m,
        |i| crate::geom::point::<2>(co, n[i] as usize),
        |i| crate::geom::point::<3>(co, n[i] as usize),
    )
}

/// Measure `m` of cell `c` as if vertex `v` stood at `x` (`x.len() == mesh.dim()`; if `v` is not
/// a node of `c` the cell is measured as it is). Same conventions as [`cell_measure`]; no
/// allocation.
#[inline]
pub fn cell_measure_moved(mesh: &Mesh, c: usize, v: usize, x: &[f64], m: Measure) -> Option<f64> {
    if mesh.dim() > 3 {
        return high_simplex_measure(mesh, c, Some((v, x)), m).flatten();
    }
    let n = mesh.cell(c);
    let co = mesh.coords();
    eval_with(
        mesh.kind(c),
        m,
        |i| {
            let u = n[i] as usize;
            if u == v {
                [x[0], x[1]]
            } else {
                crate::geom::point::<2>(co, u)
            }
        },
        |i| {
            let u = n[i] as usize;
            if u == v {
                [x[0], x[1], x[2]]
            } else {
                crate::geom::point::<3>(co, u)
            }
        },
    )
}

/// The exact validity of cell `c` with vertex `v` at `x` and, when it is valid, its measure `m`
/// (`None` when `m` does not apply or the cell is not valid): [`crate::mesh::validity::cell_validity_moved`]
/// and [`cell_measure_moved`] in one pass, a tetrahedron's orientation decided once.
pub fn cell_validity_and_measure_moved(
    mesh: &Mesh,
    c: usize,
    v: usize,
    x: &[f64],
    m: Measure,
) -> (Validity, Option<f64>) {
    if mesh.kind(c) == CellKind::Tetra {
        let (n, co) = (mesh.cell(c), mesh.coords());
        let p = [0, 1, 2, 3].map(|i| {
            let u = n[i] as usize;
            if u == v {
                [x[0], x[1], x[2]]
            } else {
                crate::geom::point::<3>(co, u)
            }
        });
        let valid = crate::mesh::validity::tetra_validity(p[0], p[1], p[2], p[3]);
        return (valid, if valid == Validity::Valid { tetra::measure_of_valid(&p, m) } else { None });
    }
    let valid = crate::mesh::validity::cell_validity_moved(mesh, c, v, x);
    (valid, if valid == Validity::Valid { cell_measure_moved(mesh, c, v, x, m) } else { None })
}

/// Measure `m` of every cell, `NaN` for invalid cells and for cells `m` does not apply to.
pub fn mesh_measure(mesh: &Mesh, m: Measure) -> Vec<f64> {
    let f = |c: usize| cell_measure(mesh, c, m).unwrap_or(f64::NAN);
    let n = mesh.n_cells();
    if n < 4096 {
        (0..n).map(f).collect()
    } else {
        (0..n).into_par_iter().map(f).collect()
    }
}

/// A "higher is better" score of a value of `m`: the value itself, or its negation when lower is
/// better; `NaN` (an invalid element) scores `-inf`, below every valid element.
#[inline]
pub fn score(m: Measure, value: f64) -> f64 {
    if value.is_nan() {
        f64::NEG_INFINITY
    } else if m.higher_is_better() {
        value
    } else {
        -value
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::BuildOptions;

    #[test]
    fn names_round_trip_and_are_unique_kebab_case() {
        assert_eq!(Measure::all().len(), INFO.len());
        for (i, m) in Measure::all().iter().enumerate() {
            assert_eq!(*m as usize, i, "ALL is in declaration order");
            assert_eq!(Measure::from_name(m.name()), Some(*m));
            assert_eq!(Measure::from_name(&m.name().to_uppercase().replace('-', "_")), Some(*m));
            assert!(m.name().bytes().all(|b| b.is_ascii_lowercase() || b == b'-'));
            assert!(["deg", "", "length", "area", "volume", "sr"].contains(&m.unit()));
            assert!(!m.description().is_empty());
            assert!(
                [CellKind::Triangle, CellKind::Quad, CellKind::Tetra].iter().any(|k| m.applies_to(*k)),
                "{m} applies to nothing"
            );
            assert_eq!(m.to_string(), m.name());
        }
        let mut names: Vec<_> = Measure::all().iter().map(|m| m.name()).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), Measure::all().len());
        assert_eq!(Measure::from_name("minimum-angle"), None);
        assert_eq!(Measure::default_for_dim(2), Measure::MinAngle);
        assert_eq!(Measure::default_for_dim(3), Measure::MinDihedral);
    }

    #[test]
    fn applicability_matches_the_documented_table() {
        use CellKind::*;
        let t = |m: Measure| [Triangle, Quad, Tetra].map(|k| m.applies_to(k));
        assert_eq!(t(Measure::MinAngle), [true, true, false]);
        assert_eq!(t(Measure::Volume), [false, false, true]);
        assert_eq!(t(Measure::ContainingRadius), [true, true, true]);
        assert_eq!(t(Measure::AspectRatio), [true, false, true]);
        assert_eq!(t(Measure::Width), [false, true, false]);
        assert_eq!(t(Measure::BankSmith), [true, false, false]);
        assert_eq!(t(Measure::MeanRatio), [false, false, true]);
    }

    #[test]
    fn score_orders_valid_above_invalid_and_respects_direction() {
        assert_eq!(score(Measure::MinAngle, 30.0), 30.0);
        assert_eq!(score(Measure::MaxAngle, 120.0), -120.0);
        assert_eq!(score(Measure::MinAngle, f64::NAN), f64::NEG_INFINITY);
        assert_eq!(score(Measure::AspectRatio, f64::NAN), f64::NEG_INFINITY);
        assert!(score(Measure::AspectRatio, 1e300) > score(Measure::AspectRatio, f64::NAN));
        assert!(score(Measure::MinAngle, 0.0) > score(Measure::MinAngle, f64::NAN));
    }

    /// A 3x3 grid of vertices split into 8 right isoceles triangles; vertex 4 is interior.
    fn grid() -> Mesh {
        let mut c = Vec::new();
        for j in 0..3 {
            for i in 0..3 {
                c.extend_from_slice(&[i as f64, j as f64]);
            }
        }
        let mut t = Vec::new();
        for j in 0..2 {
            for i in 0..2 {
                let a = j * 3 + i;
                t.extend_from_slice(&[a, a + 1, a + 4, a, a + 4, a + 3]);
            }
        }
        Mesh::build(2, c, &[(CellKind::Triangle, &t)], &BuildOptions::default()).unwrap().0
    }

    #[test]
    fn cell_measure_on_a_grid_of_right_isoceles_triangles() {
        let m = grid();
        for c in 0..m.n_cells() {
            assert!((cell_measure(&m, c, Measure::MinAngle).unwrap() - 45.0).abs() < 1e-12);
            assert!((cell_measure(&m, c, Measure::MaxAngle).unwrap() - 90.0).abs() < 1e-12);
            assert!((cell_measure(&m, c, Measure::Area).unwrap() - 0.5).abs() < 1e-15);
            assert_eq!(cell_measure(&m, c, Measure::Volume), None);
            assert_eq!(cell_measure(&m, c, Measure::Width), None);
        }
        let v = mesh_measure(&m, Measure::Area);
        assert_eq!(v.len(), m.n_cells());
        assert!(v.iter().all(|a| (a - 0.5).abs() < 1e-15));
        assert!(mesh_measure(&m, Measure::MinDihedral).iter().all(|x| x.is_nan()));
    }

    #[test]
    fn moved_measure_equals_measure_of_the_moved_mesh() {
        let m = grid();
        let x = [1.2, 0.9];
        let mut moved = m.clone();
        moved.set_point::<2>(4, x);
        for &c in m.cells_of(4) {
            let c = c as usize;
            for &q in Measure::all() {
                let a = cell_measure_moved(&m, c, 4, &x, q);
                let b = cell_measure(&moved, c, q);
                assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "{q} of cell {c}");
            }
        }
        // A cell not incident to the vertex is measured unchanged.
        let far = (0..m.n_cells()).find(|c| !m.cell(*c).contains(&4)).unwrap();
        assert_eq!(
            cell_measure_moved(&m, far, 4, &x, Measure::MinAngle),
            cell_measure(&m, far, Measure::MinAngle)
        );
    }

    #[test]
    fn moving_a_vertex_across_its_star_reports_nan_not_a_number() {
        let m = grid();
        let x = [2.5, 1.0]; // beyond the right boundary: several cells fold over
        let mut nan = 0;
        for &c in m.cells_of(4) {
            let c = c as usize;
            let inv = crate::mesh::validity::cell_validity_moved(&m, c, 4, &x) != Validity::Valid;
            let v = cell_measure_moved(&m, c, 4, &x, Measure::MinAngle).unwrap();
            assert_eq!(v.is_nan(), inv, "cell {c}: {v}");
            nan += inv as usize;
            assert_eq!(score(Measure::MinAngle, v) == f64::NEG_INFINITY, inv);
        }
        assert!(nan >= 2);
    }

    #[test]
    fn quad_and_tet_meshes_are_measured_per_kind() {
        let coords = vec![0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0, 2.0, 0.5];
        let q = [0i64, 1, 2, 3];
        let t = [1i64, 4, 2];
        let (m, _) = Mesh::build(
            2,
            coords,
            &[(CellKind::Quad, &q), (CellKind::Triangle, &t)],
            &BuildOptions::default(),
        )
        .unwrap();
        let w = mesh_measure(&m, Measure::Width);
        assert_eq!(w[0], 1.0);
        assert!(w[1].is_nan());
        let a = mesh_measure(&m, Measure::Area);
        assert!((a[0] - 1.0).abs() < 1e-15 && (a[1] - 0.5).abs() < 1e-15);

        let coords = vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let tet = [0i64, 1, 2, 3];
        let (m, _) = Mesh::build(3, coords, &[(CellKind::Tetra, &tet)], &BuildOptions::default()).unwrap();
        let d = cell_measure(&m, 0, Measure::MinDihedral).unwrap();
        assert!((d - (1.0 / 3f64.sqrt()).acos().to_degrees()).abs() < 1e-12);
        assert!((cell_measure(&m, 0, Measure::Volume).unwrap() - 1.0 / 6.0).abs() < 1e-15);
        assert_eq!(cell_measure(&m, 0, Measure::MinAngle), None);
        let x = [0.0, 0.0, -1.0];
        assert!(cell_measure_moved(&m, 0, 3, &x, Measure::Volume).unwrap().is_nan());
    }
}
