//! Weighted mixtures over a vertex star: the program of one free vertex (paper, section 3,
//! "Mixtures of criteria" and Fig. 1a).
//!
//! For a free vertex v the program is: minimise t subject to w_i q_i(x) ≤ t for every piece of
//! every criterion on every triangle of v's star, and x in the star's *kernel* — the
//! intersection, over the incident triangles, of the open halfplanes on the valid side of the
//! line through the triangle's fixed edge (Fig. 1a) — here shrunk by a strict margin.
//!
//! # Local frame
//!
//! Everything is expressed in a frame centred on v's current position and scaled by its mean
//! incident edge length h (so the current position is the origin, typical distances are 1).
//! Cell reference lengths are converted to that frame, so the program's t is the mesh badness
//! of [`cell_badness`] (up to rounding: the mesh-level badness is one closed-form evaluation
//! per cell, used for every acceptance decision, see [`cell_badness`]).
//!
//! # Kernel margin
//!
//! Each kernel halfplane is shrunk to `dist(x, line ab) ≥ δ_ab` with
//! δ_ab = min([`KERNEL_MARGIN`] · h_v, clearance_ab), h_v the vertex's frozen reference length
//! ([`Spec::vertex_scale`]) and clearance_ab the current position's distance to the line: the
//! current position always satisfies the shrunk kernel (an element that is already thinner
//! than the margin may get fatter, never thinner), no output element is ever degenerate, and
//! the margin does not creep: a vertex that sits on it is optimal for the next program too.
//! Size criteria alone can push the optimum onto the kernel boundary (the paper's Fig. 1b:
//! e.g. `max-area` shrinks the largest triangle until another one flattens); the solution then
//! sits on the margin, which is reported (`on_margin`). The remedy is to mix in a
//! scale-invariant criterion (e.g. `min-angle:1, max-area:1`): its badness grows without bound
//! as an element flattens, so the optimum stays strictly inside.

use super::{edge_length, for_each_piece, min_angle_circles, Corner, PlanarPiece, Role};
use crate::criteria::placement::KERNEL_MARGIN;
use crate::criteria::{Criterion, Spec};
use crate::mesh::validity::{triangle_validity, Validity};
use crate::mesh::{CellKind, Mesh};
use crate::qcp::{CircleFamily, Family, Halfspace};
use crate::{Error, Result};

/// The program of one vertex star in its local frame.
#[derive(Clone, Debug, Default)]
pub struct StarProgram {
    /// The vertex.
    pub vertex: usize,
    /// Frame origin: the vertex's position when the program was built.
    pub origin: [f64; 2],
    /// Frame scale: the vertex's mean incident edge length.
    pub h: f64,
    /// The x-dependent pieces (weighted, local frame).
    pub pieces: Vec<PlanarPiece>,
    /// The largest x-independent piece (a lower bound of the optimum), −inf when none.
    pub floor: f64,
    /// The shrunk kernel, local frame.
    pub kernel: Vec<Halfspace<2>>,
    /// The nominal margin [`KERNEL_MARGIN`] · h_v, in local units (lines closer to the current
    /// position use its clearance instead).
    pub margin: f64,
    /// Cells of the star.
    pub cells: Vec<u32>,
    /// Each cell of the star as the acceptance test re-evaluates it, in the order of `cells`.
    pub ring: Vec<RingCell>,
    /// The centroid of the star's link (the mean of its cells' fixed nodes), local frame: the
    /// Laplacian position, where a cold solve starts its search when it lies inside the kernel
    /// (it may not, for a star that is not convex).
    pub centre: [f64; 2],
}

impl StarProgram {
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
    /// The program's objective at local point y: max over pieces and the floor (+inf outside
    /// the domain of some piece).
    pub fn objective(&self, y: &[f64; 2]) -> f64 {
        self.pieces.iter().map(|p| p.value(y)).fold(self.floor, f64::max)
    }
    /// The smallest kernel slack b − a·y at local point y (negative when outside).
    pub fn kernel_slack(&self, y: &[f64; 2]) -> f64 {
        self.kernel.iter().map(|hs| -hs.violation(y)).fold(f64::INFINITY, f64::min)
    }
}

/// One cell of a star in mesh coordinates, with what the acceptance test needs to evaluate it
/// with the vertex moved, as [`cell_badness`] would (bit for bit) without looking the cell up
/// in the mesh again.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RingCell {
    /// The cell's fixed nodes, in the cell's cyclic order after the vertex.
    pub a: [f64; 2],
    /// (See `a`.)
    pub b: [f64; 2],
    /// Tie keys of a and b ([`crate::qcp::CircleFamily::pivot`]): their vertex ids + 1
    /// (wrapping; 0 names no vertex).
    pub keys: [u32; 2],
    /// The vertex's position in the cell's node list (0, 1 or 2).
    pub slot: u8,
    /// The cell was invalid in the input (never judged, see [`Mesh::is_frozen_cell`]).
    pub frozen: bool,
    /// The cell's frozen reference length ([`Spec::cell_scale`]).
    pub scale: f64,
    /// Its reciprocal ([`Spec::cell_inv_scale`]).
    pub inv_scale: f64,
}

impl RingCell {
    /// The cell's nodes in its node order, with the vertex at `x`.
    #[inline]
    pub fn nodes_with(&self, x: [f64; 2]) -> [[f64; 2]; 3] {
        match self.slot {
            0 => [x, self.a, self.b],
            1 => [self.b, x, self.a],
            _ => [self.a, self.b, x],
        }
    }

    /// The cell's badness with the vertex at `x` ([`moved_triangle_badness`], bit for bit), or
    /// `None` when exact predicates say it would not be valid; −inf for a frozen cell.
    #[inline]
    pub fn badness_with(&self, x: [f64; 2], spec: &Spec) -> Option<f64> {
        self.judged(x, |p, hc, inv| triangle_badness_at(p, hc, inv, spec))
    }

    /// [`Self::badness_with`] for a spec of `min-angle` alone, of weight `w` (bit for bit the
    /// same value): without the dispatch over the spec's criteria.
    #[inline(always)]
    pub fn min_angle_badness_with(&self, x: [f64; 2], w: f64) -> Option<f64> {
        self.judged(x, |p, hc, inv| match cell_frame(p, hc, inv) {
            Some((a, b, area2)) => f64::NEG_INFINITY.max(min_angle_badness(w, corner_dots(a, b), area2)),
            None => f64::INFINITY,
        })
    }

    /// −inf for a frozen cell, else [`judged_by`] `badness(nodes, scale, 1 / scale)` with the
    /// vertex at `x`.
    #[inline(always)]
    fn judged(&self, x: [f64; 2], badness: impl FnOnce([[f64; 2]; 3], f64, f64) -> f64) -> Option<f64> {
        if self.frozen {
            return Some(f64::NEG_INFINITY);
        }
        judged_by(self.nodes_with(x), |p| badness(p, self.scale, self.inv_scale))
    }
}

/// Rotates the triangle `n` so that `v` comes first; returns the two others (a, b) in order
/// and v's position in `n`.
#[inline]
fn fixed_pair(n: &[u32], v: usize) -> Option<(usize, usize, u8)> {
    let &[p, q, r, ..] = n else { return None };
    let (p, q, r) = (p as usize, q as usize, r as usize);
    if p == v {
        Some((q, r, 0))
    } else if q == v {
        Some((r, p, 1))
    } else if r == v {
        Some((p, q, 2))
    } else {
        None
    }
}

/// Builds the program of vertex `v` (which must have a star of triangles).
pub fn star_program(mesh: &Mesh, v: usize, spec: &Spec) -> Result<StarProgram> {
    let mut prog = StarProgram::default();
    star_program_into(mesh, v, spec, &mut prog)?;
    Ok(prog)
}

/// [`star_program`] into an existing program, reusing its buffers (no allocation once they
/// have grown to the largest star). On error `prog` holds no meaningful program.
pub fn star_program_into(mesh: &Mesh, v: usize, spec: &Spec, prog: &mut StarProgram) -> Result<()> {
    // The pieces buffer is moved out while the frame is filled (no allocation).
    let mut pieces = std::mem::take(&mut prog.pieces);
    pieces.clear();
    // No-op once the buffer has grown (at most three pieces per criterion and triangle).
    pieces.reserve(mesh.cells_of(v).len() * 3 * spec.terms().len());
    let r = build_star(mesh, v, spec, prog, |a, b, _, hc, c, _, _, floor| {
        for_each_cell_piece(spec, a, b, hc, c, floor, |p| {
            pieces.push(p);
            true
        })
    });
    prog.pieces = pieces;
    if r.is_err() {
        prog.pieces.clear();
    }
    r.map(|_| ())
}

/// The program of vertex `v` with its pieces as circle families in `circles` (guards: the
/// index of their cell's kernel halfplane) instead of in `prog.pieces`, which is left empty —
/// the input of [`crate::qcp::circles`], without the general pieces. Each family is
/// [`PlanarPiece::circle`] of the piece [`star_program_into`] builds at the same index, bit for
/// bit (for [`Spec::squared_circles`], [`PlanarPiece::squared_circle`]: the program is then
/// solved on the squares of the pieces). `Ok(false)` when some piece is not a circle family
/// (`circles` is then incomplete).
pub fn star_circles_into(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    prog: &mut StarProgram,
    circles: &mut Vec<CircleFamily>,
) -> Result<bool> {
    prog.pieces.clear();
    circles.clear();
    circles.reserve(mesh.cells_of(v).len() * 3 * spec.terms().len());
    if let [(Criterion::MinAngle, w)] = *spec.terms() {
        // The common case, without the general pieces (the same families, bit for bit).
        return build_star(mesh, v, spec, prog, |a, b, l, _, _, k, keys, _| {
            match min_angle_circles(a, b, l, w, k, keys) {
                Some(f) => {
                    circles.extend_from_slice(&f);
                    true
                }
                None => false,
            }
        });
    }
    let squared = spec.squared_circles();
    build_star(mesh, v, spec, prog, |a, b, _, hc, c, k, keys, floor| {
        for_each_cell_piece(spec, a, b, hc, c, floor, |p| match piece_circle(&p, squared, k, keys) {
            Some(f) => {
                circles.push(f);
                true
            }
            None => false,
        })
    })
}

/// What the general piece behind circle family `i` of `circles` measures — its cell, criterion
/// and role — for a program `prog` and its families as [`star_circles_into`] built them for
/// `spec` (`None` when `i` is out of range). The families of one cell are consecutive, in the
/// order of its pieces: `min-angle` alone makes three per cell (the angles at x, a and b);
/// otherwise the cell's pieces are rebuilt from its geometry.
pub fn circle_family_role(
    spec: &Spec,
    prog: &StarProgram,
    circles: &[CircleFamily],
    i: usize,
) -> Option<(u32, Criterion, Role)> {
    let k = circles.get(i)?.guard;
    let c = *prog.cells.get(k as usize)?;
    if let [(Criterion::MinAngle, _)] = *spec.terms() {
        const ROLES: [Role; 3] =
            [Role::Angle(Corner::Moving), Role::Angle(Corner::A), Role::Angle(Corner::B)];
        return Some((c, Criterion::MinAngle, ROLES[i % 3]));
    }
    let first = circles[..i].iter().rposition(|f| f.guard != k).map_or(0, |j| j + 1);
    let ring = prog.ring.get(k as usize)?;
    // (Which pieces a cell has depends on the criteria alone, not on the rounding of its
    // geometry: the program's own frame map serves.)
    let (a, b) = (prog.to_local(&ring.a), prog.to_local(&ring.b));
    let (mut n, mut found, mut floor) = (first, None, f64::NEG_INFINITY);
    for_each_cell_piece(spec, a, b, ring.scale / prog.h, c, &mut floor, |p| {
        if n == i {
            found = Some((p.cell, p.criterion, p.role));
            return false;
        }
        n += 1;
        true
    });
    found
}

/// A piece's circle family for the circle solver (guard `k`, tie keys `keys`): the piece's
/// own ([`PlanarPiece::circle_with_keys`]), or its square when the program is solved on
/// squares ([`PlanarPiece::squared_circle`], see [`Spec::squared_circles`]).
#[inline]
fn piece_circle(p: &PlanarPiece, squared: bool, k: usize, keys: [u32; 2]) -> Option<CircleFamily> {
    if squared {
        p.squared_circle(k)
    } else {
        p.circle_with_keys(k, keys)
    }
}

/// Hands each x-dependent piece of the triangle (x, a, b) of cell `c` (reference length `hc`)
/// to `piece`, criterion by criterion, until it returns `false` (then `false`); the
/// x-independent pieces raise `floor`.
#[inline]
fn for_each_cell_piece(
    spec: &Spec,
    a: [f64; 2],
    b: [f64; 2],
    hc: f64,
    c: u32,
    floor: &mut f64,
    mut piece: impl FnMut(PlanarPiece) -> bool,
) -> bool {
    let mut complete = true;
    for &(crit, w) in spec.terms() {
        for_each_piece(crit, a, b, hc, w, c, &mut |p| {
            if p.is_constant() {
                *floor = floor.max(p.value(&[0.0, 0.0]));
            } else if complete {
                complete = piece(p);
            }
        });
        if !complete {
            break;
        }
    }
    complete
}

/// Fills the frame, shrunk kernel, cells and ring of `prog` only, without any piece (the
/// kernel of criteria that are not programs of pieces, such as
/// [`crate::criteria::weber`]).
pub fn star_kernel_into(mesh: &Mesh, v: usize, spec: &Spec, prog: &mut StarProgram) -> Result<()> {
    prog.pieces.clear();
    build_star(mesh, v, spec, prog, |_, _, _, _, _, _, _, _| true).map(|_| ())
}

/// Fills the frame, kernel, cells, ring and floor of `prog` and hands each cell to `cell(a,
/// b, l, hc, c, k, keys, floor)`: its fixed nodes a, b in the local frame, the edge length
/// |b − a| ([`edge_length`]), its reference length, its id, its index in `prog.cells`, the tie
/// keys of a and b ([`RingCell::keys`]) and the floor of x-independent pieces to raise.
/// `cell` returns `false` to stop (the result is then `Ok(false)`).
#[inline]
fn build_star(
    mesh: &Mesh,
    v: usize,
    spec: &Spec,
    prog: &mut StarProgram,
    mut cell: impl FnMut([f64; 2], [f64; 2], f64, f64, u32, usize, [u32; 2], &mut f64) -> bool,
) -> Result<bool> {
    if mesh.dim() != 2 {
        return Err(Error::Unsupported("planar criteria need a planar mesh".into()));
    }
    let origin: [f64; 2] = mesh.point(v);
    let h = mesh.mean_edge_length(v);
    if !(h > 0.0 && h.is_finite()) {
        return Err(Error::InvalidOption(format!("vertex {v} has no incident edge")));
    }
    // One division; the frame's points are then scaled by multiplication.
    let inv_h = 1.0 / h;
    let local = |p: [f64; 2]| [(p[0] - origin[0]) * inv_h, (p[1] - origin[1]) * inv_h];
    let margin = KERNEL_MARGIN * spec.vertex_scale(v) * inv_h;
    prog.vertex = v;
    prog.origin = origin;
    prog.h = h;
    prog.margin = margin;
    prog.kernel.clear();
    prog.cells.clear();
    prog.ring.clear();
    prog.cells.extend_from_slice(mesh.cells_of(v));
    // No-ops once the buffers have grown.
    prog.kernel.reserve(prog.cells.len());
    prog.ring.reserve(prog.cells.len());
    let (cells, kernel, ring) = (&prog.cells, &mut prog.kernel, &mut prog.ring);
    let mut floor = f64::NEG_INFINITY;
    let mut complete = true;
    let mut centre = [0.0, 0.0];
    for (k, &c) in cells.iter().enumerate() {
        let cu = c as usize;
        if mesh.kind(cu) != CellKind::Triangle {
            return Err(Error::Unsupported(format!(
                "criterion '{}' applies to triangle cells only; cell {cu} is a {}",
                spec.terms()[0].0.name(),
                mesh.kind(cu).name()
            )));
        }
        let (ia, ib, slot) = fixed_pair(mesh.cell(cu), v).expect("star cell contains its vertex");
        let (ga, gb) = (mesh.point(ia), mesh.point(ib));
        let scale = spec.cell_scale(cu);
        let keys = [(ia as u32).wrapping_add(1), (ib as u32).wrapping_add(1)];
        ring.push(RingCell {
            a: ga,
            b: gb,
            keys,
            slot,
            frozen: mesh.is_frozen_cell(cu),
            scale,
            inv_scale: spec.cell_inv_scale(cu),
        });
        let (a, b) = (local(ga), local(gb));
        centre = [centre[0] + a[0] + b[0], centre[1] + a[1] + b[1]];
        let hc = scale * inv_h;
        let l = edge_length(a, b);
        if complete {
            complete = cell(a, b, l, hc, c, k, keys, &mut floor);
        }
        // Unit inward normal of a→b (left side) and the current clearance; the halfplane
        // n·(y − a) ≥ δ  ⟺  (−n)·y ≤ −n·a − δ.
        let e = [b[0] - a[0], b[1] - a[1]];
        let inv_l = 1.0 / l;
        let nrm = [-e[1] * inv_l, e[0] * inv_l];
        let clearance = -(nrm[0] * a[0] + nrm[1] * a[1]);
        let d = margin.min(clearance).max(0.0);
        kernel.push(Halfspace { a: [-nrm[0], -nrm[1]], b: -(nrm[0] * a[0] + nrm[1] * a[1]) - d });
    }
    prog.floor = floor;
    let n2 = 2.0 * cells.len() as f64;
    prog.centre = [centre[0] / n2, centre[1] / n2];
    Ok(complete)
}

/// The weighted badness of `crit` (weight `w`) on the triangle (x, a, b) with x at the origin,
/// in units of the cell's reference length, `area2` = 2A > 0 its doubled area. The closed
/// form of the maximum of the criterion's pieces at x (see [`super`]; equal to it up
/// to rounding, which `tests/place_fast_path.rs` checks), without building the pieces.
#[inline]
fn criterion_badness(crit: Criterion, w: f64, a: [f64; 2], b: [f64; 2], area2: f64) -> f64 {
    use super::reference as r;
    use Criterion as C;
    let dots = corner_dots(a, b);
    let [dot_x, dot_a, dot_b] = dots;
    match crit {
        C::MinAngle => min_angle_badness(w, dots, area2),
        C::MaxExternalAngle => w * (2.0 - SQRT3 * dot_a.min(dot_b) / area2),
        C::MaxAngle => w * (2.0 - SQRT3 * dot_x.min(dot_a).min(dot_b) / area2),
        C::MinArea => w * (2.0 * r::AREA) / area2,
        C::MaxArea => w * area2 / (2.0 * r::AREA),
        _ => length_badness(crit, w, a, b, area2),
    }
}

const SQRT3: f64 = 1.732_050_807_568_877_2;

/// The dot products of the edges meeting at each corner of the triangle (x, a, b) with x at
/// the origin, at x, a and b: each over 2A is the corner's cot θ.
#[inline(always)]
fn corner_dots(a: [f64; 2], b: [f64; 2]) -> [f64; 3] {
    let e = [b[0] - a[0], b[1] - a[1]];
    [a[0] * b[0] + a[1] * b[1], -(e[0] * a[0] + e[1] * a[1]), e[0] * b[0] + e[1] * b[1]]
}

/// [`criterion_badness`] of `min-angle` from the [`corner_dots`]: √3 w times the largest cot
/// of the triangle's angles.
#[inline(always)]
fn min_angle_badness(w: f64, [dot_x, dot_a, dot_b]: [f64; 3], area2: f64) -> f64 {
    // The largest of the three, by comparisons: the dots of a valid triangle are finite and
    // the largest is positive (two of its angles are acute), so this is
    // `dot_x.max(dot_a).max(dot_b)` bit for bit, without its NaN handling.
    let m = if dot_a > dot_x { dot_a } else { dot_x };
    let m = if dot_b > m { dot_b } else { m };
    w * SQRT3 * m / area2
}

/// [`criterion_badness`] for the criteria that need edge lengths. Kept out of line: inlined,
/// the compiler computes the square roots for every criterion, `min-angle` included.
#[inline(never)]
fn length_badness(crit: Criterion, w: f64, a: [f64; 2], b: [f64; 2], area2: f64) -> f64 {
    use super::reference as r;
    use Criterion as C;
    let e = [b[0] - a[0], b[1] - a[1]];
    // Squared lengths of xa, xb and ab.
    let (la2, lb2, l2) = (a[0] * a[0] + a[1] * a[1], b[0] * b[0] + b[1] * b[1], e[0] * e[0] + e[1] * e[1]);
    match crit {
        // (`min-width` and `max-diameter` on the triangles of a mixed mesh: a triangle's width
        // is its smallest altitude, its diameter its longest edge; see `criteria::quad`.)
        C::MinAltitude | C::MinWidth => w * r::ALTITUDE * la2.max(lb2).max(l2).sqrt() / area2,
        C::MaxExternalAltitude => w * area2 / (r::ALTITUDE * l2.sqrt()),
        C::MaxEdge | C::MaxDiameter => w * la2.max(lb2).max(l2).sqrt(),
        // Verdict's triangle scaled Jacobian, sin θ / sin 60° at the worst corner (mixed meshes):
        // the largest product of two sides over 2A.
        C::MinScaledJacobian => {
            let (la, lb, l) = (la2.sqrt(), lb2.sqrt(), l2.sqrt());
            w * r::ALTITUDE * (la * lb).max(la * l).max(lb * l) / area2
        }
        C::MaxAspectRatio => w * (SQRT3 / 2.0) * la2.max(lb2).max(l2) / area2,
        // The per-cell value of `min-total-edge-length` (which places by the vertex's sum,
        // [`crate::criteria::weber`]): the cell's perimeter over 3 h_c, like `max-perimeter`.
        C::MaxPerimeter | C::MinTotalEdgeLength => w * (l2.sqrt() + la2.sqrt() + lb2.sqrt()) / 3.0,
        C::MaxContainingRadius => {
            // The smallest containing circle: half the longest side when some angle is at
            // least 90 degrees, the circumradius otherwise.
            let l = l2.sqrt();
            let [dot_x, dot_a, dot_b] = corner_dots(a, b);
            let radius = if dot_x <= 0.0 {
                l / 2.0
            } else if dot_a <= 0.0 {
                (lb2.sqrt() / 2.0).max(l / 2.0)
            } else if dot_b <= 0.0 {
                (la2.sqrt() / 2.0).max(l / 2.0)
            } else {
                (l * la2.sqrt() * lb2.sqrt() / (2.0 * area2)).max(l / 2.0)
            };
            w * radius / r::CIRCUMRADIUS
        }
        C::MinInradius => w * r::INRADIUS * (l2.sqrt() + la2.sqrt() + lb2.sqrt()) / area2,
        C::MaxCircumradius => w * (l2.sqrt() * la2.sqrt() * lb2.sqrt() / (2.0 * area2)) / r::CIRCUMRADIUS,
        C::MinAreaLengthRatio => w * (l2 + la2 + lb2) / (2.0 * SQRT3 * area2),
        // The others need no lengths.
        C::MinAngle | C::MaxExternalAngle | C::MaxAngle | C::MinArea | C::MaxArea => {
            criterion_badness(crit, w, a, b, area2)
        }
        // Simplex criteria never reach a triangle mesh (`Spec::parse` refuses them).
        _ => f64::NAN,
    }
}

/// The frame of [`triangle_badness_at`]: the nodes p[1] and p[2] relative to p[0] in units of
/// hc (by multiplying with inv = 1 / hc when it is finite), and the doubled area of the
/// triangle there; `None` when that area is not positive.
#[inline(always)]
fn cell_frame(p: [[f64; 2]; 3], hc: f64, inv: f64) -> Option<([f64; 2], [f64; 2], f64)> {
    let o = p[0];
    // (In units of hc: no overflow or underflow.)
    let (a, b) = if inv.is_finite() {
        ([(p[1][0] - o[0]) * inv, (p[1][1] - o[1]) * inv], [(p[2][0] - o[0]) * inv, (p[2][1] - o[1]) * inv])
    } else {
        ([(p[1][0] - o[0]) / hc, (p[1][1] - o[1]) / hc], [(p[2][0] - o[0]) / hc, (p[2][1] - o[1]) / hc])
    };
    let area2 = a[0] * b[1] - a[1] * b[0];
    if area2.is_nan() || area2 <= 0.0 {
        return None;
    }
    Some((a, b, area2))
}

/// Badness of a triangle with vertices p (in the cell's node order), reference length `hc`:
/// evaluated in a frame centred on p[0] and scaled by hc. The one function behind every
/// mesh-level badness ([`cell_badness`], [`cell_badness_moved`], [`star_badness`] and the
/// placement's acceptance test), so that a cell's badness is a fixed function of its geometry
/// ([`RingCell::min_angle_badness_with`] runs the same arithmetic for `min-angle` alone: this
/// frame, then [`min_angle_badness`]).
#[inline]
fn triangle_badness_at(p: [[f64; 2]; 3], hc: f64, inv: f64, spec: &Spec) -> f64 {
    let Some((a, b, area2)) = cell_frame(p, hc, inv) else {
        // Exact predicates said valid, but the floating-point area rounds to zero.
        return f64::INFINITY;
    };
    let terms = spec.terms();
    if let [(crit, w)] = *terms {
        // (Kept apart from the loop: there, the compiler computes the values of other
        // criteria ahead of the match, divisions included, for every cell.)
        return f64::NEG_INFINITY.max(criterion_badness(crit, w, a, b, area2));
    }
    let mut worst = f64::NEG_INFINITY;
    for &(crit, w) in terms {
        worst = worst.max(criterion_badness(crit, w, a, b, area2));
    }
    worst
}

/// The badness of triangle cell `c` with its nodes at `p` (in the cell's node order), or
/// `None` when exact predicates say the triangle is not valid.
#[inline(always)]
fn judged_triangle(p: [[f64; 2]; 3], hc: f64, inv: f64, spec: &Spec) -> Option<f64> {
    judged_by(p, |p| triangle_badness_at(p, hc, inv, spec))
}

/// `badness(p)` of the triangle with nodes `p`, or `None` when exact predicates say it is not
/// valid.
#[inline(always)]
fn judged_by(p: [[f64; 2]; 3], badness: impl FnOnce([[f64; 2]; 3]) -> f64) -> Option<f64> {
    if triangle_validity(p[0], p[1], p[2]) != Validity::Valid {
        return None;
    }
    Some(badness(p))
}

/// The weighted badness of cell `c` (max over criteria and pieces); +inf when the exact
/// predicates say the cell is not valid. Quad cells are judged by
/// [`crate::criteria::quad::program::quad_cell_badness`].
pub fn cell_badness(mesh: &Mesh, c: usize, spec: &Spec) -> f64 {
    match mesh.dim() {
        3 => return crate::criteria::spatial::simplex_cell_badness::<3>(mesh, c, spec, None),
        4 => return crate::criteria::spatial::simplex_cell_badness::<4>(mesh, c, spec, None),
        5 => return crate::criteria::spatial::simplex_cell_badness::<5>(mesh, c, spec, None),
        6 => return crate::criteria::spatial::simplex_cell_badness::<6>(mesh, c, spec, None),
        _ => {}
    }
    match mesh.kind(c) {
        CellKind::Triangle => {}
        CellKind::Quad => return crate::criteria::quad::program::quad_cell_badness(mesh, c, spec),
        _ => return f64::INFINITY,
    }
    let n = mesh.cell(c);
    let p = [mesh.point(n[0] as usize), mesh.point(n[1] as usize), mesh.point(n[2] as usize)];
    judged_triangle(p, spec.cell_scale(c), spec.cell_inv_scale(c), spec).unwrap_or(f64::INFINITY)
}

/// The badness of cell `c` if vertex `v` (one of its nodes) stood at `x`, or `None` when the
/// cell would not be a valid triangle (exact predicates). [`cell_badness_moved`] is this
/// with +inf for `None`; once v is at x, [`cell_badness`] returns the same value bit for bit.
#[inline]
pub fn moved_triangle_badness(mesh: &Mesh, c: usize, v: usize, x: [f64; 2], spec: &Spec) -> Option<f64> {
    if mesh.kind(c) != CellKind::Triangle {
        return None;
    }
    let n = mesh.cell(c);
    let pt = |u: u32| if u as usize == v { x } else { mesh.point(u as usize) };
    judged_triangle([pt(n[0]), pt(n[1]), pt(n[2])], spec.cell_scale(c), spec.cell_inv_scale(c), spec)
}

/// The badness of cell `c` if vertex `v` (one of its nodes) stood at `x`; +inf when the
/// exact predicates say it would not be valid.
pub fn cell_badness_moved(mesh: &Mesh, c: usize, v: usize, x: [f64; 2], spec: &Spec) -> f64 {
    moved_triangle_badness(mesh, c, v, x, spec).unwrap_or(f64::INFINITY)
}

/// The worst badness over the star of `v`, with `v` at `x` (or where it is, for `None`).
/// Frozen cells are skipped.
pub fn star_badness(mesh: &Mesh, v: usize, x: Option<[f64; 2]>, spec: &Spec) -> f64 {
    let at = x.unwrap_or_else(|| mesh.point(v));
    mesh.cells_of(v)
        .iter()
        .filter(|&&c| !mesh.is_frozen_cell(c as usize))
        .map(|&c| cell_badness_moved(mesh, c as usize, v, at, spec))
        .fold(f64::NEG_INFINITY, f64::max)
}
