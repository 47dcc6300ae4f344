//! The program of one vertex of a quad or mixed triangle/quad mesh, and the mesh-level badness
//! of quads.
//!
//! One program holds the pieces of every cell of the star: a triangle (x, a, b) contributes
//! the planar pieces and the kernel halfplane of its fixed edge ab; a quad (x, a, c, b)
//! contributes its pieces and three halfplanes, the far side of its diagonal ab and the inner
//! sides of the lines ac and cb (strict convexity, which implies validity; see [`super`]).
//! Every halfplane is shrunk as the triangles' ([`crate::criteria::planar::program`]): to
//! distance ≥ min([`KERNEL_MARGIN`] h_v, current clearance) from its line, so that the current
//! position is always feasible and no output quad is ever degenerate.
//!
//! The frame is the planar one: centred on the vertex, scaled by its mean incident edge length.
//!
//! [`quad_badness`] is the closed-form badness of a quad (from its corners' sines and cosines,
//! edge lengths and the measures of [`crate::quality::quad`]), written independently of the
//! pieces; [`crate::criteria::cell_badness`] judges any planar cell with it or the triangles' closed forms,
//! after exact validity (strict convexity for quads).

use super::{for_each_quad_piece, for_each_triangle_piece, inradius, StarForm, StarPiece};
use crate::criteria::placement::KERNEL_MARGIN;
use crate::criteria::planar::Form;
use crate::criteria::{Criterion, Spec};
use crate::mesh::validity::{quad_validity, Validity};
use crate::mesh::{CellKind, Mesh};
use crate::qcp::{Family, Halfspace};
use crate::quality::quad as qq;
use crate::{Error, Result};

/// The program of one vertex star (triangles and quads) in its local frame.
#[derive(Clone, Debug, Default)]
pub struct QuadStarProgram {
    /// The vertex.
    pub vertex: usize,
    /// Frame origin: the vertex's position when the program was built.
    pub origin: [f64; 2],
    /// Frame scale: the vertex's mean incident edge length.
    pub h: f64,
    /// The x-dependent pieces (weighted, local frame).
    pub pieces: Vec<StarPiece>,
    /// For each piece, the index in `kernel` of its guard halfplane.
    pub guards: Vec<u32>,
    /// For each piece, the tie keys (vertex ids + 1) of its cell's two neighbours of the
    /// vertex, a and b.
    pub keys: Vec<[u32; 2]>,
    /// The largest x-independent piece, −inf when none.
    pub floor: f64,
    /// The shrunk kernel and convexity halfplanes, local frame.
    pub kernel: Vec<Halfspace<2>>,
    /// The nominal margin in local units.
    pub margin: f64,
    /// Cells of the star.
    pub cells: Vec<u32>,
    /// The mean of the vertex's neighbours (the Laplacian position), local frame.
    pub centre: [f64; 2],
}

impl QuadStarProgram {
    /// Maps a local point to mesh coordinates.
    #[inline]
    pub fn to_global(&self, y: &[f64; 2]) -> [f64; 2] {
        [self.origin[0] + self.h * y[0], self.origin[1] + self.h * y[1]]
    }
    /// Maps mesh coordinates to the local frame.
    #[inline]
    pub fn to_local(&self, x: &[f64; 2]) -> [f64; 2] {
        [(x[0] - self.origin[0]) / self.h, (x[1] - self.origin[1]) / self.h]
    }
    /// The program's objective at local point y (max over pieces and the floor).
    pub fn objective(&self, y: &[f64; 2]) -> f64 {
        self.pieces.iter().map(|p| p.value(y)).fold(self.floor, f64::max)
    }
    /// The largest value of the x-dependent pieces at y (the objective without its floor).
    pub fn movable(&self, y: &[f64; 2]) -> f64 {
        self.pieces.iter().map(|p| p.value(y)).fold(f64::NEG_INFINITY, f64::max)
    }
    /// The smallest halfplane slack at y (negative when outside).
    pub fn kernel_slack(&self, y: &[f64; 2]) -> f64 {
        self.kernel.iter().map(|hs| -hs.violation(y)).fold(f64::INFINITY, f64::min)
    }
}

/// The fixed nodes of star cell `n` of vertex `v`, in the cell's cyclic order after v: a, the
/// opposite node c (a quad's; a triangle's b) and b.
#[inline]
fn around(n: &[u32], v: usize) -> Option<[usize; 3]> {
    let i = n.iter().position(|&u| u as usize == v)?;
    let k = n.len();
    Some([n[(i + 1) % k] as usize, n[(i + 2) % k] as usize, n[(i + k - 1) % k] as usize])
}

/// The halfplane left of the line p→q (local frame) shrunk to distance ≥ min(margin,
/// clearance of the origin).
fn left_of(p: [f64; 2], q: [f64; 2], margin: f64) -> Halfspace<2> {
    let e = [q[0] - p[0], q[1] - p[1]];
    let l = e[0].hypot(e[1]);
    let nrm = [-e[1] / l, e[0] / l];
    let clearance = -(nrm[0] * p[0] + nrm[1] * p[1]);
    let d = margin.min(clearance).max(0.0);
    Halfspace { a: [-nrm[0], -nrm[1]], b: clearance - d }
}

/// Builds the program of vertex `v` of a planar mesh of triangles and quads.
pub fn quad_star_program(mesh: &Mesh, v: usize, spec: &Spec) -> Result<QuadStarProgram> {
    let mut prog = QuadStarProgram::default();
    quad_star_program_into(mesh, v, spec, &mut prog)?;
    Ok(prog)
}

/// [`quad_star_program`] into `prog`, reusing its buffers.
pub fn quad_star_program_into(mesh: &Mesh, v: usize, spec: &Spec, prog: &mut QuadStarProgram) -> Result<()> {
    if mesh.dim() != 2 {
        return Err(Error::Unsupported("quad criteria need a planar mesh".into()));
    }
    let origin: [f64; 2] = mesh.point(v);
    let h = mesh.mean_edge_length(v);
    if !(h > 0.0 && h.is_finite()) {
        return Err(Error::InvalidOption(format!("vertex {v} has no incident edge")));
    }
    let inv_h = 1.0 / h;
    let local = |u: usize| {
        let p: [f64; 2] = mesh.point(u);
        [(p[0] - origin[0]) * inv_h, (p[1] - origin[1]) * inv_h]
    };
    let margin = KERNEL_MARGIN * spec.vertex_scale(v) * inv_h;
    prog.vertex = v;
    prog.origin = origin;
    prog.h = h;
    prog.margin = margin;
    prog.pieces.clear();
    prog.guards.clear();
    prog.keys.clear();
    prog.kernel.clear();
    prog.cells.clear();
    prog.cells.extend_from_slice(mesh.cells_of(v));
    let mut floor = f64::NEG_INFINITY;
    let mut centre = [0.0, 0.0];
    let mut n_centre = 0.0;
    for &c in mesh.cells_of(v) {
        let cu = c as usize;
        let fixed = around(mesh.cell(cu), v).expect("star cell contains its vertex");
        let hc = spec.cell_scale(cu) * inv_h;
        let base = prog.kernel.len() as u32;
        let (ia, ib) = (fixed[0], fixed[2]);
        let keys = [(ia as u32).wrapping_add(1), (ib as u32).wrapping_add(1)];
        let (a, b) = (local(ia), local(ib));
        centre = [centre[0] + a[0] + b[0], centre[1] + a[1] + b[1]];
        n_centre += 2.0;
        let (pieces, guards, kk) = (&mut prog.pieces, &mut prog.guards, &mut prog.keys);
        let mut take = |p: StarPiece| {
            if let StarForm::Planar(Form::Constant(value)) = p.form {
                floor = floor.max(value);
            } else {
                guards.push(base + p.guard as u32);
                kk.push(keys);
                pieces.push(p);
            }
        };
        match mesh.kind(cu) {
            CellKind::Triangle => {
                prog.kernel.push(left_of(a, b, margin));
                for &(crit, w) in spec.terms() {
                    for_each_triangle_piece(crit, a, b, hc, w, c, &mut take);
                }
            }
            CellKind::Quad => {
                let cc = local(fixed[1]);
                prog.kernel.push(left_of(a, b, margin));
                prog.kernel.push(left_of(a, cc, margin));
                prog.kernel.push(left_of(cc, b, margin));
                for &(crit, w) in spec.terms() {
                    for_each_quad_piece(crit, a, cc, b, hc, w, c, &mut take);
                }
            }
            k => {
                return Err(Error::Unsupported(format!(
                    "quad programs take triangle and quad cells; cell {cu} is a {}",
                    k.name()
                )))
            }
        }
    }
    prog.floor = floor;
    prog.centre = [centre[0] / n_centre, centre[1] / n_centre];
    Ok(())
}

/// The weighted badness of `crit` (weight `w`) on the quad `p` (counter-clockwise, strictly
/// convex; lengths in units of the cell's reference length h, so that size criteria are 1 on
/// the square of side 1): closed forms from the corners and the measures of
/// [`crate::quality::quad`], independent of the pieces. +inf when a corner's floating-point
/// sine is not positive.
pub fn quad_badness(crit: Criterion, w: f64, p: &[[f64; 2]; 4]) -> f64 {
    let e = [0, 1, 2, 3].map(|i| [p[(i + 1) % 4][0] - p[i][0], p[(i + 1) % 4][1] - p[i][1]]);
    quad_badness_edges(crit, w, p, &e)
}

/// [`quad_badness`] given the quad's edge vectors too (e[i] from p[i] to p[i+1]): the corner
/// measures read only `e`, so a corner's value depends on its own two edges alone. (Not
/// inlined: inlined into the acceptance test's loop over the spec's terms, it cost about 480
/// instructions per `min-angle` quad instead of about 100.)
#[inline(never)]
fn quad_badness_edges(crit: Criterion, w: f64, p: &[[f64; 2]; 4], e: &[[f64; 2]; 4]) -> f64 {
    use Criterion as C;
    let e = *e;
    let len = || e.map(|d| (d[0] * d[0] + d[1] * d[1]).sqrt());
    // Corner i: the edges to p[i+1] (e[i]) and to p[i−1] (−e[i−1]).
    let corner = |i: usize| {
        let (u, v) = (e[i], [-e[(i + 3) % 4][0], -e[(i + 3) % 4][1]]);
        (u[0] * v[1] - u[1] * v[0], u[0] * v[0] + u[1] * v[1])
    };
    let sc = [0, 1, 2, 3].map(corner);
    if sc.iter().any(|&(s, _)| !(s > 0.0)) {
        return f64::INFINITY;
    }
    let cots = sc.map(|(s, c)| c / s);
    let v = match crit {
        C::MinAngle => 1.0 + cots.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        C::MaxAngle => 1.0 - cots.iter().copied().fold(f64::INFINITY, f64::min),
        C::MinArea => 1.0 / qq::signed_area(p),
        C::MaxArea => qq::signed_area(p),
        C::MaxEdge => len().iter().copied().fold(0.0, f64::max),
        C::MaxPerimeter => len().iter().sum::<f64>() / 4.0,
        C::MinWidth => 1.0 / qq::width(p),
        C::MaxDiameter => qq::diameter(p) / super::reference::DIAMETER,
        C::MaxContainingRadius => qq::containing_radius(p) / super::reference::CIRCUMRADIUS,
        C::MinInradius => match inradius(p) {
            Some((r, _, _)) => super::reference::INRADIUS / r,
            None => f64::INFINITY,
        },
        C::MinScaledJacobian => {
            let len = len();
            let sj = (0..4).map(|i| sc[i].0 / (len[i] * len[(i + 3) % 4])).fold(f64::INFINITY, f64::min);
            1.0 / sj
        }
        C::MaxCrossRatio => {
            let len = len();
            let rho = (len[0] * len[2]) / (len[1] * len[3]);
            rho.max(1.0 / rho)
        }
        C::MaxOppositeAngleSum => {
            let th = sc.map(|(s, c)| s.atan2(c));
            let sum = (th[0] + th[2]).max(th[1] + th[3]);
            1.0 - 1.0 / (sum / 2.0).tan()
        }
        _ => f64::NAN,
    };
    w * v
}

/// The weighted badness of the quad with nodes `p` (cell order) for `spec`, in a frame
/// centred on p[0] and scaled by the reference length `hc`.
///
/// The edge vectors are differences of the input coordinates, so a corner whose two edges do
/// not touch a moving vertex keeps its value bit for bit wherever that vertex goes (the frame's
/// origin p[0] may be the moving vertex): a placement that improves the other corners of the
/// quad, the opposite corner being the star's worst, is then judged against it exactly.
fn quad_badness_at(p: [[f64; 2]; 4], hc: f64, spec: &Spec) -> f64 {
    let (o, inv) = (p[0], 1.0 / hc);
    let mut q = [[0.0; 2]; 4];
    let mut e = [[0.0; 2]; 4];
    for i in 0..4 {
        let (a, b) = (p[i], p[(i + 1) % 4]);
        q[i] = [(a[0] - o[0]) * inv, (a[1] - o[1]) * inv];
        e[i] = [(b[0] - a[0]) * inv, (b[1] - a[1]) * inv];
    }
    let mut worst = f64::NEG_INFINITY;
    for &(crit, w) in spec.terms() {
        worst = worst.max(quad_badness_edges(crit, w, &q, &e));
    }
    worst
}

/// The badness of the quad with nodes `p`, or `None` when exact predicates say it is not
/// strictly convex and counter-clockwise.
pub fn judged_quad(p: [[f64; 2]; 4], hc: f64, spec: &Spec) -> Option<f64> {
    if quad_validity(p) != Validity::Valid {
        return None;
    }
    Some(quad_badness_at(p, hc, spec))
}

/// The badness of quad cell `c` (+inf when not valid by exact predicates).
pub fn quad_cell_badness(mesh: &Mesh, c: usize, spec: &Spec) -> f64 {
    let n = mesh.cell(c);
    let p = [0, 1, 2, 3].map(|k| mesh.point::<2>(n[k] as usize));
    judged_quad(p, spec.cell_scale(c), spec).unwrap_or(f64::INFINITY)
}

/// The badness of planar cell `c` (triangle or quad) if vertex `v` stood at `x`, or `None`
/// when exact predicates say it would not be valid (for a quad: strictly convex).
pub fn moved_cell_badness(mesh: &Mesh, c: usize, v: usize, x: [f64; 2], spec: &Spec) -> Option<f64> {
    match mesh.kind(c) {
        CellKind::Triangle => crate::criteria::moved_triangle_badness(mesh, c, v, x, spec),
        CellKind::Quad => {
            let n = mesh.cell(c);
            let mut p = [[0.0; 2]; 4];
            for k in 0..4 {
                p[k] = if n[k] as usize == v { x } else { mesh.point::<2>(n[k] as usize) };
            }
            judged_quad(p, spec.cell_scale(c), spec)
        }
        _ => None,
    }
}

/// The worst badness over the star of `v` with `v` at `x` (or where it is); frozen cells are
/// skipped; +inf when some cell would not be valid.
pub fn star_badness(mesh: &Mesh, v: usize, x: Option<[f64; 2]>, spec: &Spec) -> f64 {
    let at = x.unwrap_or_else(|| mesh.point(v));
    mesh.cells_of(v)
        .iter()
        .filter(|&&c| !mesh.is_frozen_cell(c as usize))
        .map(|&c| moved_cell_badness(mesh, c as usize, v, at, spec).unwrap_or(f64::INFINITY))
        .fold(f64::NEG_INFINITY, f64::max)
}
