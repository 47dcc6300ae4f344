//! The program of one free vertex of a simplex mesh (tetrahedra, d-simplices), in its local
//! frame: the pieces of every criterion on every simplex of the star and the star's kernel,
//! shrunk by the strict margin (as in the plane, [`crate::criteria::planar::program`]). A
//! volume-length program (`min-mean-ratio` or `min-volume-length` alone) can also be built
//! as the dedicated solver's families directly ([`simplex_star_families_into`]), without the
//! pieces' layout.

use super::pieces::{push_pieces, SpatialPiece};
use crate::criteria::{Criterion, Spec, KERNEL_MARGIN};
use crate::geom::{dot, sub};
use crate::mesh::Mesh;
use crate::qcp::{Family, Halfspace};
use crate::quality::simplex as sx;

/// The program of one simplex-mesh vertex star (local frame: origin at the vertex, unit its
/// mean incident edge length).
#[derive(Clone, Debug)]
pub struct SimplexProgram<const D: usize> {
    /// The vertex.
    pub vertex: usize,
    /// Frame origin (the vertex's position when the program was built).
    pub origin: [f64; D],
    /// Frame scale.
    pub h: f64,
    /// The x-dependent pieces (weighted, local frame).
    pub pieces: Vec<SpatialPiece<D>>,
    /// The largest x-independent piece, −inf when none.
    pub floor: f64,
    /// The shrunk kernel: one halfspace per simplex of the star, in the order of `cells`.
    pub kernel: Vec<Halfspace<D>>,
    /// Cells of the star (judged ones: frozen cells are left out).
    pub cells: Vec<u32>,
    /// The centroid of the star's link vertices (local frame).
    pub centre: [f64; D],
    /// The program's level is the badness to this power (1 but for `min-mean-ratio` alone,
    /// solved as `min-volume-length`: the mean ratio is the volume-length ratio to the power
    /// 2/d, so both have the same optimal point, and the volume-length pieces need no
    /// fractional powers).
    pub exponent: f64,
}

impl<const D: usize> Default for SimplexProgram<D> {
    fn default() -> Self {
        SimplexProgram {
            vertex: 0,
            origin: [0.0; D],
            h: 1.0,
            pieces: Vec::new(),
            floor: f64::NEG_INFINITY,
            kernel: Vec::new(),
            cells: Vec::new(),
            centre: [0.0; D],
            exponent: 1.0,
        }
    }
}

impl<const D: usize> SimplexProgram<D> {
    /// Maps a local point to mesh coordinates.
    pub fn to_global(&self, y: &[f64; D]) -> [f64; D] {
        let mut x = self.origin;
        for i in 0..D {
            x[i] += self.h * y[i];
        }
        x
    }
    /// The program's objective at local y (max over pieces and the floor).
    pub fn objective(&self, y: &[f64; D]) -> f64 {
        Family::max_value(&self.pieces, y, self.floor)
    }
    /// The badness of a program level `t` (undoes [`Self::exponent`]).
    pub fn badness_of(&self, t: f64) -> f64 {
        if self.exponent == 1.0 {
            t
        } else if t > 0.0 {
            t.powf(1.0 / self.exponent)
        } else {
            t
        }
    }
    /// The program's objective at local y in badness units.
    pub fn objective_badness(&self, y: &[f64; D]) -> f64 {
        self.badness_of(self.objective(y))
    }
    /// The smallest kernel slack at local y, as a distance (negative outside).
    pub fn kernel_slack(&self, y: &[f64; D]) -> f64 {
        self.kernel.iter().map(|hs| -hs.violation(y) / dot(hs.a, hs.a).sqrt()).fold(f64::INFINITY, f64::min)
    }
}

/// Builds the program of vertex `v` of a simplex mesh of dimension D into `prog` (buffers
/// reused).
pub fn simplex_star_program_into<const D: usize>(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    prog: &mut SimplexProgram<D>,
) {
    simplex_star_program_terms_into(mesh, v, spec, spec.terms(), prog)
}

/// [`simplex_star_program_into`] with the weighted criteria `terms` in place of the spec's
/// (its frozen scales kept): the surrogate programs of the local criteria
/// ([`super::local::surrogate_terms`]).
pub fn simplex_star_program_terms_into<const D: usize>(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    terms: &[(Criterion, f64)],
    prog: &mut SimplexProgram<D>,
) {
    simplex_star_programs_into(mesh, v, spec, terms, prog, None)
}

/// [`simplex_star_program_terms_into`] of `terms` into `prog` and, when `second` is given, of
/// its terms into its program, in one pass over the star: the frame, the cells' fixed nodes,
/// the kernel and the centre are computed once and shared (the local criteria build their
/// program and their surrogate's together). Each program is the same, bit for bit, as when
/// built alone.
pub fn simplex_star_programs_into<const D: usize>(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    terms: &[(Criterion, f64)],
    prog: &mut SimplexProgram<D>,
    second: Option<(&[(Criterion, f64)], &mut SimplexProgram<D>)>,
) {
    star_into(mesh, v, spec, terms, prog, second, None);
}

/// The weight of the one `min-volume-length` family per cell that the spec's program of
/// `terms` consists of (`min-mean-ratio` of weight w: w^(d/2), its volume-length power), and
/// the program's exponent; `None` for any other terms.
pub fn volume_length_weight(terms: &[(Criterion, f64)], d: usize) -> Option<(f64, f64)> {
    match terms {
        [(Criterion::MinMeanRatio, w)] => {
            let e = d as f64 / 2.0;
            Some((if *w == 1.0 { 1.0 } else { w.powf(e) }, e))
        }
        [(Criterion::MinVolumeLength, w)] => Some((*w, 1.0)),
        _ => None,
    }
}

/// The spec's program of the star of `v` when it is a volume-length program (see
/// [`volume_length_weight`]): everything of [`simplex_star_program_into`] but the pieces,
/// which go to `fams` directly as the families of the dedicated solver
/// ([`crate::qcp::powquad`]; family i is the piece of `prog.cells[i]`), bit for bit what
/// [`super::pieces::as_powquad_into`] makes of the pieces. `false` when the spec's terms are
/// not of that kind or a family is outside the solver's class (`prog` and `fams` then
/// unspecified: build the whole program).
pub fn simplex_star_families_into<const D: usize>(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    prog: &mut SimplexProgram<D>,
    fams: &mut Vec<crate::qcp::powquad::PowQuad<D>>,
) -> bool {
    fams.clear();
    volume_length_weight(spec.terms(), D).is_some()
        && star_into(mesh, v, spec, spec.terms(), prog, None, Some(fams))
}

/// [`simplex_star_programs_into`], or with `fams` given the families of
/// [`simplex_star_families_into`] instead of the pieces of `prog` (`false` when one is not of
/// the dedicated solver's class).
fn star_into<const D: usize>(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    terms: &[(Criterion, f64)],
    prog: &mut SimplexProgram<D>,
    mut second: Option<(&[(Criterion, f64)], &mut SimplexProgram<D>)>,
    mut fams: Option<&mut Vec<crate::qcp::powquad::PowQuad<D>>>,
) -> bool {
    let vl = if fams.is_some() { volume_length_weight(terms, D) } else { None };
    let origin: [f64; D] = mesh.point(v);
    let h = {
        let s = spec.vertex_scale(v);
        if s > 0.0 && s.is_finite() {
            s
        } else {
            1.0
        }
    };
    for p in std::iter::once(&mut *prog).chain(second.as_mut().map(|(_, p)| &mut **p)) {
        p.vertex = v;
        p.origin = origin;
        p.h = h;
        p.pieces.clear();
        p.kernel.clear();
        p.cells.clear();
        p.floor = f64::NEG_INFINITY;
        p.exponent = 1.0;
        p.centre = [0.0; D];
    }
    let margin = KERNEL_MARGIN * spec.vertex_scale(v) / h;
    let mut centre = [0.0; D];
    let mut n_link = 0usize;
    for &c in mesh.cells_of(v) {
        let c = c as usize;
        if mesh.is_frozen_cell(c) {
            continue;
        }
        let nodes = mesh.cell(c);
        let slot = nodes.iter().position(|&u| u as usize == v).unwrap_or(0);
        let mut f = [[0.0; D]; 8];
        let mut k = 0;
        for &u in nodes {
            if u as usize != v {
                let p: [f64; D] = mesh.point(u as usize);
                for i in 0..D {
                    f[k][i] = (p[i] - origin[i]) / h;
                }
                for i in 0..D {
                    centre[i] += f[k][i];
                }
                n_link += 1;
                k += 1;
            }
        }
        // Moving v to the front of a positively oriented node list is `slot` transpositions:
        // swap two fixed nodes when that is odd, so that det[f_i − x] > 0 on the valid side.
        if slot % 2 == 1 {
            f.swap(0, 1);
        }
        let fixed = &f[..D];
        // Kernel: F(x) = N·(f_1 − x) > 0, shrunk to a distance of min(margin, clearance).
        let mut dirs = [[0.0; D]; 8];
        for i in 1..D {
            dirs[i - 1] = sub(f[i], f[0]);
        }
        let nrm = sx::cross_nd::<D>(&dirs[..D - 1]);
        let f0 = dot(nrm, f[0]);
        if let (Some(fams), Some((w, e))) = (fams.as_mut(), vl) {
            prog.exponent = e;
            if !super::pieces::push_volume_length_family(w, fixed, (nrm, f0), fams) {
                return false;
            }
        } else {
            let hc = spec.cell_scale(c) / h;
            push_terms(terms, fixed, hc, c as u32, prog);
            if let Some((t2, p2)) = second.as_mut() {
                push_terms(t2, fixed, hc, c as u32, p2);
            }
        }
        let len = dot(nrm, nrm).sqrt();
        let clearance = if len > 0.0 { f0 / len } else { 0.0 };
        let delta = margin.min(clearance).max(0.0);
        // −N·x ≤ −(δ |N| − N·f_1)  ⇔  N·x ≤ N·f_1 − δ |N|.
        let hs = Halfspace { a: nrm, b: f0 - delta * len };
        prog.kernel.push(hs);
        prog.cells.push(c as u32);
        if let Some((_, p2)) = second.as_mut() {
            p2.kernel.push(hs);
            p2.cells.push(c as u32);
        }
    }
    if n_link > 0 {
        for c in centre.iter_mut() {
            *c /= n_link as f64;
        }
    }
    prog.centre = centre;
    if let Some((_, p2)) = second {
        p2.centre = centre;
    }
    true
}

/// Pushes the pieces of the weighted criteria `terms` on one cell (fixed nodes `fixed` in the
/// local frame, scale `hc`) into `prog` and sets its exponent.
fn push_terms<const D: usize>(
    terms: &[(Criterion, f64)],
    fixed: &[[f64; D]],
    hc: f64,
    cell: u32,
    prog: &mut SimplexProgram<D>,
) {
    match terms {
        [(Criterion::MinMeanRatio, w)] => {
            let e = D as f64 / 2.0;
            prog.exponent = e;
            // (1^e = 1 exactly: the usual weight skips the power, once per cell.)
            let we = if *w == 1.0 { 1.0 } else { w.powf(e) };
            push_pieces(Criterion::MinVolumeLength, we, fixed, hc, cell, &mut prog.pieces, &mut prog.floor);
        }
        terms => {
            prog.exponent = 1.0;
            for &(crit, w) in terms {
                push_pieces(crit, w, fixed, hc, cell, &mut prog.pieces, &mut prog.floor);
            }
        }
    }
}

/// The program of vertex `v` (see [`simplex_star_program_into`]).
pub fn simplex_star_program<const D: usize>(mesh: &Mesh, v: usize, spec: &Spec) -> SimplexProgram<D> {
    let mut p = SimplexProgram::default();
    simplex_star_program_into(mesh, v, spec, &mut p);
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::generate::{grid_boundary, kuhn_grid, perturb_points, perturbed_cube};
    use crate::mesh::{BuildOptions, CellKind};

    /// The directly built families of every free vertex of `mesh` are the pieces' families
    /// bit for bit, with the same frame, kernel, cells, centre and exponent.
    fn check_direct<const D: usize>(mesh: &Mesh) {
        for (name, w) in [("min-mean-ratio", 1.0), ("min-mean-ratio", 0.7), ("min-volume-length", 1.3)] {
            let spec = Spec::parse(&[(name.to_string(), w)], mesh).unwrap();
            let (mut full, mut direct) = (SimplexProgram::<D>::default(), SimplexProgram::<D>::default());
            let (mut from_pieces, mut fams) = (Vec::new(), Vec::new());
            let mut checked = 0;
            for v in (0..mesh.n_vertices()).filter(|&v| !mesh.is_fixed(v)) {
                simplex_star_program_into(mesh, v, &spec, &mut full);
                assert!(super::super::pieces::as_powquad_into(&full.pieces, &mut from_pieces));
                assert!(simplex_star_families_into(mesh, v, &spec, &mut direct, &mut fams));
                assert_eq!(fams, from_pieces);
                assert!(direct.pieces.is_empty());
                assert_eq!(direct.kernel, full.kernel);
                assert_eq!(direct.cells, full.cells);
                assert_eq!((direct.origin, direct.h, direct.centre), (full.origin, full.h, full.centre));
                assert_eq!((direct.exponent, direct.floor), (full.exponent, full.floor));
                let mut x = [0.0; D];
                for (i, c) in x.iter_mut().enumerate() {
                    *c = 0.01 * (i as f64 + 1.0) * if i % 2 == 0 { 1.0 } else { -1.0 };
                }
                let a = fams.iter().map(|f| Family::value(f, &x)).fold(full.floor, f64::max);
                assert_eq!(a.to_bits(), full.objective(&x).to_bits());
                checked += 1;
            }
            assert!(checked >= 8, "{checked} vertices");
        }
        // Other terms are not volume-length programs.
        let spec = Spec::parse(&[("min-mean-ratio".to_string(), 1.0), ("min-volume".to_string(), 1.0)], mesh)
            .unwrap();
        let (mut p, mut fams) = (SimplexProgram::<D>::default(), Vec::new());
        let v = (0..mesh.n_vertices()).find(|&v| !mesh.is_fixed(v)).unwrap();
        assert!(!simplex_star_families_into(mesh, v, &spec, &mut p, &mut fams));
    }

    #[test]
    fn direct_families_are_the_pieces_families() {
        check_direct::<3>(&perturbed_cube(512, 0.3, 7));
        let (mut c4, t4) = kuhn_grid(4, 3);
        perturb_points(&mut c4, 4, &t4, &grid_boundary(4, 3), 0.3, 5);
        let k4 = Mesh::build(4, c4, &[(CellKind::Simplex4, &t4)], &BuildOptions::default()).unwrap().0;
        check_direct::<4>(&k4);
    }
}
