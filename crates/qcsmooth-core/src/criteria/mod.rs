//! Named optimisation criteria: each builds the constraint families of one vertex star.
//!
//! A criterion `min-X` raises the minimum of X over the star, `max-X` lowers its maximum. Every
//! criterion is expressed as a *badness* (smaller is better) so that one star's program is
//! "minimise t subject to w_i q_i(x) ≤ t" (paper, section 3), and a weighted mixture of criteria
//! is the weighted maximum max_i w_i q_i (section 3, "Mixtures of criteria").
//!
//! # Normalisation (what makes weights meaningful)
//!
//! - Shape criteria (angles, aspect ratio, area-length ratio) are scale-free and equal 1 on
//!   the equilateral triangle.
//! - Size criteria (area, altitude, edge, perimeter, containing radius, inradius) equal 1 on
//!   the equilateral triangle whose side is the cell's *reference length* h_c: the mean, over
//!   the cell's three vertices, of the vertex's mean incident edge length, measured when the
//!   [`Spec`] is parsed and then frozen. Freezing makes every cell's badness a fixed function of
//!   its geometry for the whole run, so that "the star's worst badness never rises" implies "the
//!   mesh's worst never rises"; being local, it keeps mixtures balanced on graded meshes.
//!
//! So `min-angle:1, max-edge:1` asks that no angle be much worse than 60° *and* no edge much
//! longer than the local length scale, with equal concern for both.
//!
//! # Reporting
//!
//! [`Criterion::report`] converts an (unweighted) badness to the user's value, monotonically:
//! degrees for angles, the classical ratio for aspect ratio and Bank–Smith, and for size
//! criteria the size relative to the cell's reference (1 on the local equilateral triangle) —
//! relative, so that the mesh's worst reported value is that of its worst cell and never
//! gets worse while the badness does not. [`Criterion::absolute`] gives the quantity in mesh
//! units for one cell. A [`Spec`] with one criterion reports in that criterion's unit; a
//! mixture reports its badness (dimensionless, 1 = equilateral-like, larger is worse). Quads
//! are normalised on the square ([`quad`]); an angle criterion on a mesh of triangles and
//! quads reports its badness too (the two kinds' ideal angles differ).
//!
//! # Scope
//!
//! Triangles ([`planar`], the paper's section 3), quadrilaterals and mixed triangle/quad
//! meshes ([`quad`], section 4) and simplices of dimension 3 to 6 ([`spatial`], sections 5
//! and 6); each criterion names the dimensions it applies to ([`Criterion::applies_to_dim`])
//! and whether it has a quad meaning ([`Criterion::applies_to_quads`]). A criterion on a mesh
//! of a kind or dimension it does not apply to is refused with [`crate::Error::Unsupported`]
//! naming the criterion and the kind.

pub mod curved;
pub mod placement;
pub mod planar;
pub mod quad;
pub mod spatial;
pub mod weber;

pub use placement::{PlaceOptions, PlacementStatus, Solver, KERNEL_MARGIN, MARGIN_ACTIVE_TOL, STAY_TOL};
pub use planar::place::{
    place_vertex, place_vertex_in, place_vertex_solved_by, place_vertex_with, PieceId, PlaceOutcome,
    PlaceWorkspace, Placement,
};
pub use planar::program::{
    cell_badness, cell_badness_moved, circle_family_role, moved_triangle_badness, star_badness,
    star_circles_into, star_program, star_program_into, StarProgram,
};
pub use planar::{PlanarPiece, Role};

use crate::error::{Error, Result};
use crate::mesh::{CellKind, Mesh};

/// A named planar triangle criterion.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Criterion {
    /// Raise the minimum angle (all three angles of every triangle).
    MinAngle,
    /// Lower the maximum angle at the fixed vertices.
    MaxExternalAngle,
    /// Raise the minimum area.
    MinArea,
    /// Lower the maximum area.
    MaxArea,
    /// Raise the minimum altitude (all three altitudes).
    MinAltitude,
    /// Lower the maximum altitude from the moving vertex onto the fixed edge.
    MaxExternalAltitude,
    /// Lower the maximum edge length.
    MaxEdge,
    /// Lower the maximum aspect ratio (longest side over shortest altitude).
    MaxAspectRatio,
    /// Lower the maximum perimeter.
    MaxPerimeter,
    /// Lower the maximum radius of the smallest containing circle.
    MaxContainingRadius,
    /// Raise the minimum inradius.
    MinInradius,
    /// Raise the minimum Bank–Smith area-length ratio 4√3 A / Σ l².
    MinAreaLengthRatio,
    /// Lower the maximum angle (all three angles). Not quasi-convex (the region where the
    /// angle at the moving vertex is small enough is the complement of a disk; paper, section
    /// 3 "Angle" and section 7): placed by local descent from the current position, never
    /// certified globally optimal.
    MaxAngle,
    /// Raise the minimum volume of the simplices (tetrahedra and d-simplices).
    MinVolume,
    /// Lower the maximum volume.
    MaxVolume,
    /// Lower the maximum measure of the faces (facets) of every simplex.
    MaxFaceArea,
    /// Lower the maximum sum of the edge lengths of a simplex.
    MaxTotalEdgeLength,
    /// Lower the maximum sum of the facet measures of a simplex.
    MaxTotalFaceArea,
    /// Raise the minimum dihedral angle about the axes made of fixed vertices only.
    MinExternalDihedral,
    /// Lower the maximum dihedral angle about the axes made of fixed vertices only.
    MaxExternalDihedral,
    /// Raise the minimum solid angle (all four vertices of every tetrahedron).
    MinSolidAngle,
    /// Raise the minimum solid angle at the moving vertex.
    MinInteriorSolidAngle,
    /// Raise the minimum mean ratio (1 on the regular simplex).
    MinMeanRatio,
    /// Raise the minimum volume-length ratio V / l_rms^d (1 on the regular simplex).
    MinVolumeLength,
    // Local spatial criteria (not quasi-convex; see `spatial::local`).
    /// Raise the minimum dihedral angle (every ridge of every simplex). Not quasi-convex:
    /// placed by local descent.
    MinDihedral,
    /// Raise the minimum sine of the dihedral angles (penalises small and large ones). Not
    /// quasi-convex: placed by local descent.
    MinSineDihedral,
    /// Lower the maximum dihedral angle (every ridge). Not quasi-convex: local descent.
    MaxDihedral,
    /// Raise the minimum radius ratio d r / R. Not quasi-convex: local descent.
    MinRadiusRatio,
    // -- Regions bounded by lines and circles, solved by the lifting (paper, Theorem 5).
    /// Lower the maximum circumradius. Not quasi-convex (the region where the circumradius is
    /// small enough is a disk minus a disk, a lune; paper, section 3): solved exactly by the
    /// lifting of [`crate::qcp::lifting`], like `max-angle`.
    MaxCircumradius,
    // Quadrilateral criteria (paper, section 4; see [`quad`]).
    /// Raise the minimum width of the quads: the smallest distance from a vertex to the line
    /// of an edge not incident to it.
    MinWidth,
    /// Lower the maximum diameter of the quads (longest edge or diagonal).
    MaxDiameter,
    /// Raise the minimum scaled Jacobian of the quads (Verdict's: the smallest sine of a
    /// corner angle, 1 on the rectangle). Not quasi-convex at the moving corner: placed by
    /// local descent.
    MinScaledJacobian,
    /// Lower the maximum cross ratio of the quads: max(ρ, 1/ρ) with ρ = |p0p1| |p2p3| /
    /// (|p1p2| |p3p0|), the modulus of the complex cross ratio of the four corners (products
    /// of opposite sides; 1 wherever the two products agree: squares, rectangles, rhombi,
    /// kites). Not quasi-convex (its regions are bounded by Apollonius circles about the
    /// moving vertex's neighbours): placed by local descent.
    MaxCrossRatio,
    /// Lower the maximum sum of two opposite angles of the quads (the larger of the two sums,
    /// ≥ 180°, exactly 180° on cyclic quads: how far from cyclic the quad is). Not
    /// quasi-convex (a disk's complement through the moving vertex's neighbours): placed by
    /// local descent.
    MaxOppositeAngleSum,
    // -- A sum, not a maximum (see [`weber`]).
    /// Lower the sum of the lengths of the edges at the moving vertex (the mesh's total edge
    /// length): the Weber problem with the kernel as constraints, convex, solved to its global
    /// optimum by [`weber`]. Not a max-type program: never mixed with other criteria.
    MinTotalEdgeLength,
}

const DEG: f64 = 180.0 / std::f64::consts::PI;
const SQRT3: f64 = 1.732_050_807_568_877_2;

impl Criterion {
    /// Every criterion, in catalogue order.
    pub const ALL: [Criterion; 35] = [
        Criterion::MinAngle,
        Criterion::MaxExternalAngle,
        Criterion::MinArea,
        Criterion::MaxArea,
        Criterion::MinAltitude,
        Criterion::MaxExternalAltitude,
        Criterion::MaxEdge,
        Criterion::MaxAspectRatio,
        Criterion::MaxPerimeter,
        Criterion::MaxContainingRadius,
        Criterion::MinInradius,
        Criterion::MinAreaLengthRatio,
        Criterion::MaxAngle,
        Criterion::MinVolume,
        Criterion::MaxVolume,
        Criterion::MaxFaceArea,
        Criterion::MaxTotalEdgeLength,
        Criterion::MaxTotalFaceArea,
        Criterion::MinExternalDihedral,
        Criterion::MaxExternalDihedral,
        Criterion::MinSolidAngle,
        Criterion::MinInteriorSolidAngle,
        Criterion::MinMeanRatio,
        Criterion::MinVolumeLength,
        // Local spatial criteria.
        Criterion::MinDihedral,
        Criterion::MinSineDihedral,
        Criterion::MaxDihedral,
        Criterion::MinRadiusRatio,
        // -- Solved by the lifting.
        Criterion::MaxCircumradius,
        Criterion::MinWidth,
        Criterion::MaxDiameter,
        Criterion::MinScaledJacobian,
        Criterion::MaxCrossRatio,
        Criterion::MaxOppositeAngleSum,
        // -- A sum (see [`weber`]).
        Criterion::MinTotalEdgeLength,
    ];

    /// The criteria that apply to meshes of dimension `dim`, in catalogue order.
    pub fn for_dim(dim: usize) -> impl Iterator<Item = Criterion> {
        Criterion::ALL.into_iter().filter(move |c| c.applies_to_dim(dim))
    }

    /// CLI name.
    pub const fn name(self) -> &'static str {
        match self {
            Criterion::MinAngle => "min-angle",
            Criterion::MaxExternalAngle => "max-external-angle",
            Criterion::MinArea => "min-area",
            Criterion::MaxArea => "max-area",
            Criterion::MinAltitude => "min-altitude",
            Criterion::MaxExternalAltitude => "max-external-altitude",
            Criterion::MaxEdge => "max-edge",
            Criterion::MaxAspectRatio => "max-aspect-ratio",
            Criterion::MaxPerimeter => "max-perimeter",
            Criterion::MaxContainingRadius => "max-containing-radius",
            Criterion::MinInradius => "min-inradius",
            Criterion::MinAreaLengthRatio => "min-area-length-ratio",
            Criterion::MaxAngle => "max-angle",
            Criterion::MinVolume => "min-volume",
            Criterion::MaxVolume => "max-volume",
            Criterion::MaxFaceArea => "max-face-area",
            Criterion::MaxTotalEdgeLength => "max-total-edge-length",
            Criterion::MaxTotalFaceArea => "max-total-face-area",
            Criterion::MinExternalDihedral => "min-external-dihedral",
            Criterion::MaxExternalDihedral => "max-external-dihedral",
            Criterion::MinSolidAngle => "min-solid-angle",
            Criterion::MinInteriorSolidAngle => "min-interior-solid-angle",
            Criterion::MinMeanRatio => "min-mean-ratio",
            Criterion::MinVolumeLength => "min-volume-length",
            // Local spatial criteria.
            Criterion::MinDihedral => "min-dihedral",
            Criterion::MinSineDihedral => "min-sine-dihedral",
            Criterion::MaxDihedral => "max-dihedral",
            Criterion::MinRadiusRatio => "min-radius-ratio",
            // -- Solved by the lifting.
            Criterion::MaxCircumradius => "max-circumradius",
            Criterion::MinWidth => "min-width",
            Criterion::MaxDiameter => "max-diameter",
            Criterion::MinScaledJacobian => "min-scaled-jacobian",
            Criterion::MaxCrossRatio => "max-cross-ratio",
            Criterion::MaxOppositeAngleSum => "max-opposite-angle-sum",
            Criterion::MinTotalEdgeLength => "min-total-edge-length",
        }
    }

    /// Parses a CLI name.
    pub fn from_name(s: &str) -> Option<Criterion> {
        Criterion::ALL.iter().copied().find(|c| c.name() == s)
    }

    /// Whether the criterion depends on the element's size (then it is measured against the
    /// cell's reference length, and alone it can put the optimum on the kernel margin).
    pub const fn is_size(self) -> bool {
        !matches!(
            self,
            Criterion::MinAngle
                | Criterion::MaxExternalAngle
                | Criterion::MaxAspectRatio
                | Criterion::MinAreaLengthRatio
                | Criterion::MaxAngle
                | Criterion::MinExternalDihedral
                | Criterion::MaxExternalDihedral
                | Criterion::MinSolidAngle
                | Criterion::MinInteriorSolidAngle
                | Criterion::MinMeanRatio
                | Criterion::MinVolumeLength
                | Criterion::MinDihedral
                | Criterion::MinSineDihedral
                | Criterion::MaxDihedral
                | Criterion::MinRadiusRatio
                | Criterion::MinScaledJacobian
                | Criterion::MaxCrossRatio
                | Criterion::MaxOppositeAngleSum
        )
    }

    /// Whether the criterion applies to quadrilaterals (the quad meaning of the name, see
    /// [`quad`]); on a mixed mesh each cell is judged by its own kind's meaning.
    pub const fn applies_to_quads(self) -> bool {
        quad::applies(self)
    }

    /// Whether the criterion applies to planar triangles (`dim == 2`) or to simplices of
    /// dimension `dim` ≥ 3 (tetrahedra, d-simplices; see [`spatial`]).
    pub const fn applies_to_dim(self, dim: usize) -> bool {
        use Criterion as C;
        match self {
            C::MinAltitude
            | C::MaxExternalAltitude
            | C::MaxEdge
            | C::MaxContainingRadius
            | C::MinTotalEdgeLength => {
                dim >= 2 && dim <= spatial::MAX_SIMPLEX_DIM
            }
            C::MinVolume
            | C::MaxVolume
            | C::MaxFaceArea
            | C::MaxTotalEdgeLength
            | C::MaxTotalFaceArea
            | C::MinExternalDihedral
            | C::MaxExternalDihedral
            | C::MinMeanRatio
            | C::MinVolumeLength
            // Local spatial criteria.
            | C::MinDihedral
            | C::MinSineDihedral
            | C::MaxDihedral
            | C::MinRadiusRatio => dim >= 3 && dim <= spatial::MAX_SIMPLEX_DIM,
            // Exterior solid angles: quasi-convex in 3D (paper, section 6); open beyond. The
            // interior one is quasi-convex in every dimension (Theorem 4); beyond 3D it is an
            // integral (`quality::solid_angle`), nested twice in 6D: too slow to place by.
            C::MinSolidAngle => dim == 3,
            C::MinInteriorSolidAngle => dim >= 3 && dim <= 5,
            // Quad-only criteria (see [`Criterion::applies_to_quads`]).
            C::MinWidth | C::MaxDiameter | C::MinScaledJacobian | C::MaxCrossRatio | C::MaxOppositeAngleSum => {
                false
            }
            _ => dim == 2,
        }
    }

    /// Whether every piece of the criterion is a circle family (sublevel sets disks or
    /// halfplanes at every level, see [`planar::PlanarPiece::circle`]), so that its programs
    /// go to the dedicated solver of [`crate::qcp::circles`].
    pub const fn circle_pieces(self) -> bool {
        matches!(
            self,
            Criterion::MinAngle
                | Criterion::MaxExternalAngle
                | Criterion::MinArea
                | Criterion::MaxArea
                | Criterion::MaxExternalAltitude
                | Criterion::MaxAspectRatio
                | Criterion::MinAreaLengthRatio
        )
    }

    /// Whether the criterion's families are quasi-convex, so that its placement is a global
    /// optimum (LP-type driver with a certificate); otherwise it is placed by the lifting when
    /// [`Criterion::liftable`], else by local descent.
    pub const fn quasi_convex(self) -> bool {
        !matches!(
            self,
            Criterion::MaxAngle
                | Criterion::MaxCircumradius
                | Criterion::MinScaledJacobian
                | Criterion::MaxCrossRatio
                | Criterion::MaxOppositeAngleSum
                // Local spatial criteria.
                | Criterion::MinDihedral
                | Criterion::MinSineDihedral
                | Criterion::MaxDihedral
                | Criterion::MinRadiusRatio
        )
    }

    /// Whether every region {badness ≤ t} of the criterion is, on each triangle, an
    /// intersection of halfplanes, disks and complements of disks (the paper's remark after
    /// Theorem 5): then a program of such criteria only, quasi-convex or not, is solved to its
    /// global optimum by the lifting of [`crate::qcp::lifting`] (`max-angle` and
    /// `max-circumradius`, alone or mixed with the circle criteria and `max-edge`; on quads
    /// `max-angle` with the quad circle criteria, `max-edge` and `max-diameter`, whose pieces
    /// are squared distances).
    pub const fn liftable(self) -> bool {
        self.circle_pieces()
            || matches!(
                self,
                Criterion::MaxEdge
                    | Criterion::MaxAngle
                    | Criterion::MaxCircumradius
                    | Criterion::MaxDiameter
            )
    }

    /// Whether a larger reported value is better (`min-X` criteria) or worse (`max-X`).
    pub const fn higher_is_better(self) -> bool {
        matches!(
            self,
            Criterion::MinAngle
                | Criterion::MinArea
                | Criterion::MinAltitude
                | Criterion::MinInradius
                | Criterion::MinAreaLengthRatio
                | Criterion::MinVolume
                | Criterion::MinExternalDihedral
                | Criterion::MinSolidAngle
                | Criterion::MinInteriorSolidAngle
                | Criterion::MinMeanRatio
                | Criterion::MinVolumeLength
                | Criterion::MinDihedral
                | Criterion::MinSineDihedral
                | Criterion::MinRadiusRatio
                | Criterion::MinWidth
                | Criterion::MinScaledJacobian
        )
    }

    /// Unit of the reported value: `deg` for angles, `ratio` for the classical shape ratios,
    /// `rel` for size criteria (the quantity over that of the equilateral triangle of side
    /// the cell's reference length; see the module docs).
    pub const fn unit(self) -> &'static str {
        match self {
            Criterion::MinAngle
            | Criterion::MaxExternalAngle
            | Criterion::MaxAngle
            | Criterion::MinExternalDihedral
            | Criterion::MaxExternalDihedral
            | Criterion::MinDihedral
            | Criterion::MaxDihedral
            | Criterion::MaxOppositeAngleSum => "deg",
            Criterion::MinSineDihedral | Criterion::MinRadiusRatio => "ratio",
            Criterion::MinSolidAngle | Criterion::MinInteriorSolidAngle => "sr",
            Criterion::MaxAspectRatio
            | Criterion::MinAreaLengthRatio
            | Criterion::MinMeanRatio
            | Criterion::MinVolumeLength
            | Criterion::MinScaledJacobian
            | Criterion::MaxCrossRatio => "ratio",
            _ => "rel",
        }
    }

    /// One-line description, with the badness used as level function.
    pub const fn description(self) -> &'static str {
        match self {
            Criterion::MinAngle => {
                "raise the smallest angle; badness sqrt3*cot(angle) per angle (disks at the moving vertex, halfplanes at fixed ones; Fig. 2d, 2e)"
            }
            Criterion::MaxExternalAngle => {
                "lower the largest angle at the fixed vertices; badness 2 - sqrt3*cot(angle) (halfplanes; Fig. 2c)"
            }
            Criterion::MinArea => "raise the smallest area; badness A_h/A with A_h the equilateral area of side h (halfplanes; Fig. 2b)",
            Criterion::MaxArea => "lower the largest area; badness A/A_h (halfplanes; Fig. 2a)",
            Criterion::MinAltitude => {
                "raise the smallest altitude (every vertex); badness H_h/altitude with H_h the regular simplex's (halfplanes; Fig. 2b, 2d; in d >= 3 a halfspace for the moving vertex's and a wedge of two halfspaces through the fixed points of each other facet)"
            }
            Criterion::MaxExternalAltitude => {
                "lower the largest altitude from the moving vertex onto the fixed edge or facet; badness altitude/H_h (halfplanes / halfspaces parallel to the fixed facet; Fig. 2a)"
            }
            Criterion::MaxEdge => "lower the longest edge; badness length/h (disks or balls about the fixed vertices; Fig. 2h)",
            Criterion::MaxAspectRatio => {
                "lower the aspect ratio longest side / shortest altitude, split per side; badness (sqrt3/2)l^2/(2A) (disks tangent to the fixed edge, halfplanes; Fig. 2f, 2b)"
            }
            Criterion::MaxPerimeter => "lower the largest perimeter; badness P/(3h) (ellipses; Fig. 2g)",
            Criterion::MaxContainingRadius => {
                "lower the radius of the smallest containing circle or sphere; badness R/R_h (three tangent arcs; in 3D 7 patches of spheres and tori; Fig. 2i, section 5)"
            }
            Criterion::MinInradius => "raise the smallest inradius; badness (h/(2 sqrt3))/r (convex, section 3 'Inradius')",
            Criterion::MinAreaLengthRatio => {
                "raise the smallest Bank-Smith ratio 4 sqrt3 A/sum(l^2); badness its inverse (disks on the bisector of the fixed edge)"
            }
            Criterion::MaxAngle => {
                "lower the largest angle; badness 2 - sqrt3*cot(angle); NOT quasi-convex (complements of disks at the moving vertex, halfplanes at the fixed ones): solved exactly by the lifting (Theorem 5)"
            }
            Criterion::MinVolume => "raise the smallest volume; badness V_h/V with V_h the regular simplex's of side h (halfspaces parallel to the fixed facet; section 5)",
            Criterion::MaxVolume => "lower the largest volume; badness V/V_h (halfspaces parallel to the fixed facet; section 5)",
            Criterion::MaxFaceArea => {
                "lower the largest face (facet) measure; badness A/A_h (cylinders about the lines of the fixed edges in 3D, a ball times the affine hull of the fixed points in d dimensions; section 5)"
            }
            Criterion::MaxTotalEdgeLength => "lower the largest sum of edge lengths of a simplex; badness sum/(E h) (a sum of distances: convex)",
            Criterion::MaxTotalFaceArea => "lower the largest sum of facet measures of a simplex; badness sum/((d+1) A_h) (a sum of norms: convex)",
            Criterion::MinExternalDihedral => {
                "raise the smallest dihedral angle about an axis of fixed vertices; badness cot(angle)/cot(angle_reg) (halfspaces through the axis; section 5)"
            }
            Criterion::MaxExternalDihedral => {
                "lower the largest dihedral angle about an axis of fixed vertices; badness 2 - cot(angle)/cot(angle_reg) (halfspaces through the axis; section 5)"
            }
            Criterion::MinSolidAngle => {
                "raise the smallest solid angle of every tetrahedron (3D only); badness cot(omega/2)/cot(omega_reg/2) (Theorem 4 at the moving vertex, circular cones at the fixed ones; section 6)"
            }
            Criterion::MinInteriorSolidAngle => {
                "raise the smallest solid angle at the moving vertex; badness cot(omega/2)/cot(omega_reg/2) in 3D, omega_reg/omega in 4D and 5D (an orthant probability by quadrature) (quasi-convex by Theorem 4)"
            }
            Criterion::MinMeanRatio => {
                "raise the smallest mean ratio (V/V_reg(l_rms))^(2/d); badness its inverse ({l_rms^2 <= c t V^(2/d)}: convex below concave)"
            }
            Criterion::MinVolumeLength => {
                "raise the smallest volume-length ratio V/V_reg(l_rms); badness its inverse ({l_rms^d <= c t V}: convex below affine)"
            }
            // Local spatial criteria.
            Criterion::MinDihedral => {
                "raise the smallest dihedral angle (every ridge); badness cot(angle)/cot(angle_reg); NOT quasi-convex (ridges through the moving vertex): local descent, no global guarantee"
            }
            Criterion::MinSineDihedral => {
                "raise the smallest sine of the dihedral angles (small and large angles alike); badness sin(angle_reg)/sin(angle); NOT quasi-convex: local descent, no global guarantee"
            }
            Criterion::MaxDihedral => {
                "lower the largest dihedral angle (every ridge); badness 2 - cot(angle)/cot(angle_reg); NOT quasi-convex: local descent, no global guarantee"
            }
            Criterion::MinRadiusRatio => {
                "raise the smallest radius ratio d r/R (inradius over circumradius); badness its inverse; NOT quasi-convex (the circumradius): local descent, no global guarantee"
            }
            // -- Solved by the lifting.
            Criterion::MaxCircumradius => {
                "lower the largest circumradius; badness R/R_h with R_h = h/sqrt3; NOT quasi-convex (a disk minus a disk through the fixed edge): solved exactly by the lifting (Theorem 5)"
            }
            Criterion::MinWidth => {
                "quads: raise the smallest width (vertex to the line of a non-incident edge); badness h/width (six halfplane families through the fixed points; section 4); the triangles of a mixed mesh by their smallest altitude"
            }
            Criterion::MaxDiameter => {
                "quads: lower the longest edge or diagonal; badness diameter/(sqrt2 h) (disks about the two neighbours and the opposite vertex; section 4); the triangles of a mixed mesh by their longest edge"
            }
            Criterion::MinScaledJacobian => {
                "quads: raise the smallest scaled Jacobian (Verdict: min sine of a corner); badness its inverse; the triangles of a mixed mesh by Verdict's triangle one (min sine over sin 60 deg); NOT quasi-convex at the moving corner: local descent"
            }
            Criterion::MaxCrossRatio => {
                "quads: lower the cross ratio max(rho, 1/rho), rho = |p0p1||p2p3|/(|p1p2||p3p0|) (products of opposite sides); badness that ratio, 1 on the square; NOT quasi-convex (Apollonius circles about the neighbours): local descent"
            }
            Criterion::MaxOppositeAngleSum => {
                "quads: lower the larger sum of two opposite angles (180 deg exactly on cyclic quads); badness 1 - cot(sum/2); NOT quasi-convex (a disk's complement through the neighbours): local descent"
            }
            Criterion::MinTotalEdgeLength => {
                "lower the mesh's total edge length: each vertex at the minimum of the sum of its edge lengths in its kernel (Weber problem, convex, barrier Newton with a KKT certificate); reported as the total over its value at the start; a sum, not mixable"
            }
        }
    }

    /// Converts an unweighted badness `t` to the reported value (see [`Criterion::unit`]):
    /// degrees for angles, the aspect ratio l_max/h_min, the Bank–Smith ratio in (0, 1], and
    /// for size criteria the relative size (1 on the local equilateral triangle; the badness
    /// itself for `max-X`, its inverse for `min-X`). A monotone function of `t`, so the
    /// mesh's worst badness and its worst reported value belong to the same cell.
    pub fn report(self, t: f64) -> f64 {
        match self {
            Criterion::MinAngle => SQRT3.atan2(t) * DEG,
            Criterion::MaxExternalAngle | Criterion::MaxAngle => SQRT3.atan2(2.0 - t) * DEG,
            Criterion::MaxAspectRatio => 2.0 * t / SQRT3,
            Criterion::MinAreaLengthRatio => 1.0 / t,
            Criterion::MinArea | Criterion::MinAltitude | Criterion::MinInradius => 1.0 / t,
            Criterion::MinVolume | Criterion::MinMeanRatio | Criterion::MinVolumeLength => 1.0 / t,
            Criterion::MinWidth | Criterion::MinScaledJacobian => 1.0 / t,
            // t = 1 − cot(S/2), S/2 in [90°, 180°).
            Criterion::MaxOppositeAngleSum => 2.0 * 1f64.atan2(1.0 - t) * DEG,
            Criterion::MinExternalDihedral => spatial::reference::TAN_DIHEDRAL_3.atan2(t) * DEG,
            Criterion::MaxExternalDihedral => spatial::reference::TAN_DIHEDRAL_3.atan2(2.0 - t) * DEG,
            Criterion::MinSolidAngle | Criterion::MinInteriorSolidAngle => {
                2.0 * spatial::reference::TAN_HALF_SOLID_3.atan2(t)
            }
            Criterion::MinDihedral
            | Criterion::MaxDihedral
            | Criterion::MinSineDihedral
            | Criterion::MinRadiusRatio => self.report_in(t, 3),
            _ => t,
        }
    }

    /// Inverse of [`Criterion::report`].
    pub fn badness_of(self, v: f64) -> f64 {
        match self {
            Criterion::MinAngle => SQRT3 / (v / DEG).tan(),
            Criterion::MaxExternalAngle | Criterion::MaxAngle => 2.0 - SQRT3 / (v / DEG).tan(),
            Criterion::MaxAspectRatio => v * SQRT3 / 2.0,
            Criterion::MinAreaLengthRatio => 1.0 / v,
            Criterion::MinArea | Criterion::MinAltitude | Criterion::MinInradius => 1.0 / v,
            Criterion::MinVolume | Criterion::MinMeanRatio | Criterion::MinVolumeLength => 1.0 / v,
            Criterion::MinWidth | Criterion::MinScaledJacobian => 1.0 / v,
            Criterion::MaxOppositeAngleSum => 1.0 - 1.0 / (v / (2.0 * DEG)).tan(),
            Criterion::MinExternalDihedral => spatial::reference::TAN_DIHEDRAL_3 / (v / DEG).tan(),
            Criterion::MaxExternalDihedral => 2.0 - spatial::reference::TAN_DIHEDRAL_3 / (v / DEG).tan(),
            Criterion::MinSolidAngle | Criterion::MinInteriorSolidAngle => {
                spatial::reference::TAN_HALF_SOLID_3 / (v / 2.0).tan()
            }
            Criterion::MinDihedral
            | Criterion::MaxDihedral
            | Criterion::MinSineDihedral
            | Criterion::MinRadiusRatio => self.badness_of_in(v, 3),
            _ => v,
        }
    }

    /// [`Criterion::report`] on simplices of dimension `dim`: the same for every criterion but
    /// the dihedral ones, whose reference angle is arccos(1/dim), and the solid angle at the
    /// moving vertex beyond 3D, whose badness there is Ω_reg / Ω (reported in hypersteradians:
    /// the measure of the cone's trace on the unit sphere).
    pub fn report_in(self, t: f64, dim: usize) -> f64 {
        use spatial::reference as r;
        match self {
            Criterion::MinDihedral | Criterion::MinExternalDihedral if dim >= 3 => {
                1.0f64.atan2(t * r::cot_dihedral(dim)) * DEG
            }
            Criterion::MaxDihedral | Criterion::MaxExternalDihedral if dim >= 3 => {
                1.0f64.atan2((2.0 - t) * r::cot_dihedral(dim)) * DEG
            }
            Criterion::MinInteriorSolidAngle if dim > 3 => r::solid_angle(dim) / t,
            Criterion::MinSineDihedral if dim >= 3 => r::sin_dihedral(dim) / t,
            Criterion::MinRadiusRatio => 1.0 / t,
            _ => self.report(t),
        }
    }

    /// Inverse of [`Criterion::report_in`].
    pub fn badness_of_in(self, v: f64, dim: usize) -> f64 {
        use spatial::reference as r;
        match self {
            Criterion::MinDihedral | Criterion::MinExternalDihedral if dim >= 3 => {
                1.0 / ((v / DEG).tan() * r::cot_dihedral(dim))
            }
            Criterion::MaxDihedral | Criterion::MaxExternalDihedral if dim >= 3 => {
                2.0 - 1.0 / ((v / DEG).tan() * r::cot_dihedral(dim))
            }
            Criterion::MinInteriorSolidAngle if dim > 3 => r::solid_angle(dim) / v,
            Criterion::MinSineDihedral if dim >= 3 => r::sin_dihedral(dim) / v,
            Criterion::MinRadiusRatio => 1.0 / v,
            _ => self.badness_of(v),
        }
    }

    /// The quantity itself, in mesh units (degrees for angles), of a cell with unweighted
    /// badness `t` and reference length `h`: e.g. the longest edge for `max-edge`, the smallest
    /// area for `min-area`.
    pub fn absolute(self, t: f64, h: f64) -> f64 {
        use planar::reference as r;
        match self {
            Criterion::MinArea => r::AREA * h * h / t,
            Criterion::MaxArea => t * r::AREA * h * h,
            // (A triangle's width is its smallest altitude, its diameter its longest edge: the
            // triangle meanings of the quad criteria on a mixed mesh.)
            Criterion::MinAltitude | Criterion::MinWidth => r::ALTITUDE * h / t,
            Criterion::MaxExternalAltitude => t * r::ALTITUDE * h,
            Criterion::MaxEdge | Criterion::MaxDiameter => t * h,
            Criterion::MaxPerimeter | Criterion::MinTotalEdgeLength => 3.0 * t * h,
            Criterion::MaxContainingRadius | Criterion::MaxCircumradius => t * r::CIRCUMRADIUS * h,
            Criterion::MinInradius => r::INRADIUS * h / t,
            _ => self.report(t),
        }
    }

    /// [`Criterion::absolute`] for cells of dimension `dim` (2: triangles; 3 and more:
    /// simplices, measured against the regular simplex of side `h`, see [`spatial::reference`]).
    pub fn absolute_in(self, t: f64, h: f64, dim: usize) -> f64 {
        if dim == 2 {
            return self.absolute(t, h);
        }
        use spatial::reference as r;
        let d = dim as i32;
        match self {
            Criterion::MinVolume => r::volume(dim) * h.powi(d) / t,
            Criterion::MaxVolume => t * r::volume(dim) * h.powi(d),
            Criterion::MinAltitude => r::altitude(dim) * h / t,
            Criterion::MaxExternalAltitude => t * r::altitude(dim) * h,
            Criterion::MaxEdge => t * h,
            Criterion::MaxFaceArea => t * r::volume(dim - 1) * h.powi(d - 1),
            Criterion::MaxTotalEdgeLength | Criterion::MinTotalEdgeLength => {
                t * (dim * (dim + 1) / 2) as f64 * h
            }
            Criterion::MaxTotalFaceArea => t * (dim + 1) as f64 * r::volume(dim - 1) * h.powi(d - 1),
            Criterion::MaxContainingRadius => t * r::circumradius(dim) * h,
            _ => self.report_in(t, dim),
        }
    }

    /// Cell kinds the criterion applies to.
    pub const fn kinds(self) -> &'static [CellKind] {
        use CellKind as K;
        if matches!(self, Criterion::MinInteriorSolidAngle) {
            return &[K::Tetra, K::Simplex4, K::Simplex5];
        }
        match (self.applies_to_dim(2), self.applies_to_dim(4), self.applies_to_quads()) {
            (true, true, true) => &[K::Triangle, K::Quad, K::Tetra, K::Simplex4, K::Simplex5, K::Simplex6],
            (true, true, false) => &[K::Triangle, K::Tetra, K::Simplex4, K::Simplex5, K::Simplex6],
            (false, true, _) => &[K::Tetra, K::Simplex4, K::Simplex5, K::Simplex6],
            (true, false, true) => &[K::Triangle, K::Quad],
            (true, false, false) => &[K::Triangle],
            (false, false, true) => &[K::Quad],
            (false, false, false) => &[K::Tetra],
        }
    }
}

/// Catalogue entry of a criterion (for `qcsmooth criteria [--json]`).
#[derive(Clone, Debug, PartialEq)]
pub struct CriterionInfo {
    /// CLI name.
    pub name: &'static str,
    /// Cell kinds it applies to.
    pub kinds: &'static [CellKind],
    /// Dimensions of the cells it applies to: 2 (triangles), 3 (tetrahedra), and the larger
    /// dimensions of d-simplex meshes given through the API.
    pub dims: Vec<usize>,
    /// Whether its families are quasi-convex (globally optimal placement).
    pub quasi_convex: bool,
    /// Whether its regions are lines, disks and complements of disks, so that alone or mixed
    /// with such criteria it is solved exactly by the lifting ([`Criterion::liftable`]).
    pub liftable: bool,
    /// Whether it measures size (alone, its optimum can sit on the kernel margin).
    pub size: bool,
    /// Unit of the reported value.
    pub unit: &'static str,
    /// One-line description.
    pub description: &'static str,
}

/// Every implemented criterion (the non-quasi-convex ones are marked and are placed by local
/// descent).
pub fn catalogue() -> Vec<CriterionInfo> {
    Criterion::ALL
        .iter()
        .map(|&c| CriterionInfo {
            name: c.name(),
            kinds: c.kinds(),
            dims: (2..=crate::criteria::spatial::MAX_SIMPLEX_DIM)
                .filter(|&d| c.applies_to_dim(d) || (d == 2 && c.applies_to_quads()))
                .collect(),
            quasi_convex: c.quasi_convex(),
            liftable: c.liftable(),
            size: c.is_size(),
            unit: c.unit(),
            description: c.description(),
        })
        .collect()
}

/// The default criterion when none is given.
pub const DEFAULT_CRITERION: Criterion = Criterion::MinAngle;

/// The default criterion of simplex meshes of dimension 3 and more (see the README for the
/// measurements behind the choice).
pub const DEFAULT_SPATIAL_CRITERION: Criterion = Criterion::MinMeanRatio;

/// The default criterion for meshes of dimension `dim`.
pub const fn default_criterion(dim: usize) -> Criterion {
    if dim == 2 {
        DEFAULT_CRITERION
    } else {
        DEFAULT_SPATIAL_CRITERION
    }
}

/// A parsed weighted mixture of criteria, bound to a mesh's frozen reference lengths.
///
/// The smallest and largest weight a criterion term may have.
pub const MIN_WEIGHT: f64 = 1e-6;
/// See [`MIN_WEIGHT`].
pub const MAX_WEIGHT: f64 = 1e6;

/// Invariants: at least one term; names distinct; weights in [`MIN_WEIGHT`, `MAX_WEIGHT`]; every term
/// applies to the mesh's dimension ([`Criterion::applies_to_dim`]) and, on a mesh with quads,
/// to quads ([`Criterion::applies_to_quads`]) and, when it has triangles too, to triangles; `cell_scale.len()` equals the mesh's cell count, every entry positive;
/// `cell_inv_scale` holds their reciprocals; `vertex_scale.len()` equals its vertex count.
#[derive(Clone, Debug, PartialEq)]
pub struct Spec {
    terms: Vec<(Criterion, f64)>,
    dim: usize,
    /// Which planar cell kinds the mesh holds (see [`quad::Cells`]).
    cells: quad::Cells,
    /// Per cell, whether it is a quad (empty when the mesh has none).
    quad_cell: Vec<bool>,
    cell_scale: Vec<f64>,
    cell_inv_scale: Vec<f64>,
    vertex_scale: Vec<f64>,
}

impl Spec {
    /// Parses `(name, weight)` pairs for `mesh` (an empty list means `min-angle`).
    pub fn parse(items: &[(String, f64)], mesh: &Mesh) -> Result<Spec> {
        let hv: Vec<f64> = (0..mesh.n_vertices()).map(|v| mesh.mean_edge_length(v)).collect();
        Spec::parse_with(items, mesh, quad::Cells::of(mesh), hv)
    }

    /// [`Spec::parse`] for a piece of a larger mesh: `cells`, the cell kinds of the whole
    /// mesh, and `hv`, every local vertex's mean incident edge length in the whole mesh (its
    /// frozen length scale), replace what the piece alone would give.
    pub fn parse_with(
        items: &[(String, f64)],
        mesh: &Mesh,
        cells: quad::Cells,
        hv: Vec<f64>,
    ) -> Result<Spec> {
        let mut terms: Vec<(Criterion, f64)> = Vec::new();
        for (name, w) in items {
            let c = Criterion::from_name(name.trim()).ok_or_else(|| {
                let known: Vec<&str> = Criterion::ALL.iter().map(|c| c.name()).collect();
                Error::InvalidOption(format!("unknown criterion '{name}' (known: {})", known.join(", ")))
            })?;
            if !(w.is_finite() && *w > 0.0) {
                return Err(Error::InvalidOption(format!(
                    "criterion '{name}' has weight {w}; weights must be positive and finite"
                )));
            }
            if !(MIN_WEIGHT..=MAX_WEIGHT).contains(w) {
                // (Only the weights' ratios matter; far from 1 the weighted badness leaves the
                // range the solvers' tolerances are set for, or overflows.)
                return Err(Error::InvalidOption(format!(
                    "criterion '{name}' has weight {w}; weights must lie in [{MIN_WEIGHT:e}, {MAX_WEIGHT:e}] (only their ratios matter)"
                )));
            }
            if terms.iter().any(|(d, _)| *d == c) {
                return Err(Error::InvalidOption(format!("criterion '{name}' is given more than once")));
            }
            terms.push((c, *w));
        }
        if terms.len() > 1 && terms.iter().any(|(c, _)| *c == Criterion::MinTotalEdgeLength) {
            return Err(Error::InvalidOption(
                "criterion 'min-total-edge-length' is a sum of edge lengths, not a maximum: it cannot be mixed with other criteria".into(),
            ));
        }
        let dim = mesh.dim();
        if terms.is_empty() {
            terms.push((default_criterion(dim), 1.0));
        }
        if cells != quad::Cells::Simplices {
            quad::check_terms(&terms, cells)?;
        } else if let Some((c, _)) = terms.iter().find(|(c, _)| !c.applies_to_dim(dim)) {
            let what = if dim == 2 { "triangle meshes".to_string() } else { format!("{dim}-simplex meshes") };
            let hint = match c {
                Criterion::MinSolidAngle if dim > 3 => {
                    " (the convexity of exterior solid angles is open beyond 3D; use min-interior-solid-angle, quasi-convex in every dimension, or min-mean-ratio)"
                }
                Criterion::MinInteriorSolidAngle if dim > 5 => {
                    " (a 6-dimensional solid angle is a doubly nested integral, too slow to place by; use min-mean-ratio)"
                }
                _ => "",
            };
            let here = if dim == 2 { "the mesh has triangle cells" } else { "the mesh has simplex cells" };
            return Err(Error::Unsupported(format!(
                "criterion '{}' does not apply to {what}; {here}{hint}",
                c.name()
            )));
        }
        let want = CellKind::simplex(dim).unwrap_or(CellKind::Tetra);
        if let Some(k) =
            mesh.kinds_present().into_iter().find(|k| *k != want && cells == quad::Cells::Simplices)
        {
            return Err(Error::Unsupported(format!(
                "criterion '{}' applies to {} cells only; the mesh has {} cells",
                terms[0].0.name(),
                want.name(),
                k.name()
            )));
        }
        let cell_scale: Vec<f64> = (0..mesh.n_cells())
            .map(|c| {
                let n = mesh.cell(c);
                let s = n.iter().map(|&u| hv[u as usize]).sum::<f64>() / n.len() as f64;
                if s > 0.0 && s.is_finite() {
                    s
                } else {
                    1.0
                }
            })
            .collect();
        let cell_inv_scale = cell_scale.iter().map(|&s| 1.0 / s).collect();
        let quad_cell = if cells == quad::Cells::Simplices {
            Vec::new()
        } else {
            (0..mesh.n_cells()).map(|c| mesh.kind(c) == CellKind::Quad).collect()
        };
        Ok(Spec { terms, dim, cells, quad_cell, cell_scale, cell_inv_scale, vertex_scale: hv })
    }

    /// Which planar cell kinds the mesh holds: simplices only (triangles or d-simplices),
    /// quads only, or both triangles and quads.
    #[inline]
    pub fn cells(&self) -> quad::Cells {
        self.cells
    }

    /// Whether cell `c` is a quad.
    #[inline]
    pub fn is_quad_cell(&self, c: usize) -> bool {
        self.quad_cell.get(c).copied().unwrap_or(false)
    }

    /// The single criterion whose unit the spec reports in, its weight, and whether the quad
    /// meaning of its value is reported ([`quad::report`]); `None` for a mixture, and for an
    /// angle criterion on a mesh of triangles and quads (whose two meanings have different
    /// ideal angles: the badness is reported, 1 on the ideal element of each kind).
    fn reporting(&self) -> Option<(Criterion, f64, bool)> {
        let (c, w) = self.single()?;
        if !quad::kind_dependent_report(c) {
            return Some((c, w, false));
        }
        match self.cells {
            quad::Cells::Simplices => Some((c, w, false)),
            quad::Cells::Quads => Some((c, w, true)),
            quad::Cells::Mixed => None,
        }
    }

    /// Dimension of the mesh the spec was parsed for (2: triangles; 3 and more: simplices).
    #[inline]
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The weighted criteria.
    pub fn terms(&self) -> &[(Criterion, f64)] {
        &self.terms
    }

    /// Frozen reference length of cell `c`.
    #[inline]
    pub fn cell_scale(&self, c: usize) -> f64 {
        self.cell_scale[c]
    }

    /// 1 / [`Spec::cell_scale`] (computed once: +inf when the scale is that small).
    #[inline]
    pub fn cell_inv_scale(&self, c: usize) -> f64 {
        self.cell_inv_scale[c]
    }

    /// Frozen reference length of vertex `v`: its mean incident edge length when the spec was
    /// parsed (the unit of its kernel margin, see [`KERNEL_MARGIN`]).
    #[inline]
    pub fn vertex_scale(&self, v: usize) -> f64 {
        self.vertex_scale[v]
    }

    /// Whether the spec has a single criterion (then values are reported in its unit).
    pub fn single(&self) -> Option<(Criterion, f64)> {
        if self.terms.len() == 1 {
            Some(self.terms[0])
        } else {
            None
        }
    }

    /// Whether the spec is `min-total-edge-length` (alone: it is never mixed), placed by
    /// [`weber`] and swept by its own loop rather than as a max-type program.
    pub fn total_edge_length(&self) -> bool {
        matches!(self.terms[..], [(Criterion::MinTotalEdgeLength, _)])
    }

    /// Whether every criterion's pieces are circle families ([`Criterion::circle_pieces`]).
    pub fn circle_pieces(&self) -> bool {
        self.terms.iter().all(|(c, _)| c.circle_pieces())
    }

    /// Whether the spec is `max-edge` alone, whose pieces are weighted distances to the link
    /// vertices: their squares are circle families (disks about the link vertices,
    /// [`PlanarPiece::squared_circle`]), and the maximum of the squares is the square of the
    /// maximum, so its programs are solved by the circle solver on the squares.
    pub fn squared_circles(&self) -> bool {
        matches!(self.terms[..], [(Criterion::MaxEdge, _)])
    }

    /// Whether the circle families [`star_circles_into`] builds come in triples with one
    /// denominator each, bit for bit ([`crate::qcp::circles::shares_denominators`]):
    /// `min-angle` alone, whose three families of a cell are its angles over its doubled area.
    pub fn angle_triples(&self) -> bool {
        matches!(self.terms[..], [(Criterion::MinAngle, _)])
    }

    /// Whether the programs of this spec go to the circle solver ([`Spec::circle_pieces`] or
    /// [`Spec::squared_circles`]).
    pub fn circle_solvable(&self) -> bool {
        self.circle_pieces() || self.squared_circles()
    }

    /// Whether every criterion is quasi-convex (then placements are certified global optima).
    pub fn quasi_convex(&self) -> bool {
        self.terms.iter().all(|(c, _)| c.quasi_convex())
    }

    /// Whether the programs are not quasi-convex but every criterion is
    /// [`Criterion::liftable`]: then they are solved to their global optimum by the lifting
    /// ([`crate::qcp::lifting`]), and by local descent only where it cannot decide.
    pub fn lifted(&self) -> bool {
        !self.quasi_convex() && self.terms.iter().all(|(c, _)| c.liftable())
    }

    /// Whether placements are global optima (quasi-convex, or solved by the lifting).
    pub fn global(&self) -> bool {
        self.quasi_convex() || self.lifted()
    }

    /// Whether every criterion measures size (alone they can put optima on the kernel margin;
    /// the remedy is mixing in a scale-invariant criterion such as `min-angle`).
    pub fn size_only(&self) -> bool {
        self.terms.iter().all(|(c, _)| c.is_size())
    }

    /// Display name: `min-angle`, or `min-angle:1+max-edge:0.5` for a mixture.
    pub fn name(&self) -> String {
        if let [(c, w)] = self.terms[..] {
            if w == 1.0 {
                return c.name().to_string();
            }
        }
        self.terms.iter().map(|(c, w)| format!("{}:{}", c.name(), w)).collect::<Vec<_>>().join("+")
    }

    /// Unit of reported values ("badness" for a mixture).
    pub fn unit(&self) -> &'static str {
        match self.reporting() {
            Some((c, _, _)) => c.unit(),
            None => "badness",
        }
    }

    /// The (weighted) badness of a reported value: the inverse of [`Spec::report`]. Since
    /// `report` is monotone, a badness t is worse than the reported threshold `value`
    /// (see [`Spec::worse_than`]) exactly when t exceeds this, up to rounding at the threshold.
    pub fn badness_threshold(&self, value: f64) -> f64 {
        match self.reporting() {
            Some((k, w, true)) => w * quad::badness_of(k, value),
            Some((k, w, false)) => w * k.badness_of_in(value, self.dim),
            None => value,
        }
    }

    /// Whether a larger reported value is better.
    pub fn higher_is_better(&self) -> bool {
        match self.reporting() {
            Some((c, _, _)) => c.higher_is_better(),
            None => false,
        }
    }

    /// Converts a (weighted) badness `t` to the reported value (a monotone map).
    pub fn report(&self, t: f64) -> f64 {
        match self.reporting() {
            Some((k, w, true)) => quad::report(k, t / w),
            Some((k, w, false)) => k.report_in(t / w, self.dim),
            None => t,
        }
    }

    /// The quantity of cell `c` with (weighted) badness `t` in mesh units, for a single
    /// criterion (see [`Criterion::absolute`]); the badness itself for a mixture.
    pub fn absolute(&self, t: f64, c: usize) -> f64 {
        match self.reporting() {
            Some((k, w, _)) if self.is_quad_cell(c) => quad::absolute(k, t / w, self.cell_scale[c]),
            Some((k, w, _)) => k.absolute_in(t / w, self.cell_scale[c], self.dim),
            None => t,
        }
    }

    /// Whether reported value `value` is worse than `threshold` (strictly).
    pub fn worse_than(&self, value: f64, threshold: f64) -> bool {
        if self.higher_is_better() {
            value < threshold
        } else {
            value > threshold
        }
    }
}
