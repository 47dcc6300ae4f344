//! The input boundary surface, frozen at the start of a run, for the boundary vertices that a
//! surface tolerance lets leave it (curved boundaries, [`crate::criteria::curved`]).
//!
//! - **Facets of a vertex**: the boundary facets around it (edges of a planar mesh, triangles of
//!   a tetrahedral one: facets of its star used by one cell), with the input coordinates and
//!   the outward unit normal (pointing away from the cell's opposite vertex).
//! - **Eligible vertices** ([`InputSurface::curved`]): boundary vertices classified `Corner`
//!   ([`super::features`]; flat features slide instead) that are not held, of a planar or
//!   tetrahedral mesh, whose input facets are all within [`SMOOTH_SURFACE_ANGLE_DEG`] of each
//!   other (every pair of outward normals, not only neighbouring ones, so that the tip of a
//!   cone stays too); a planar vertex also needs exactly two boundary edges; and none of the
//!   nodes of its boundary facets may slide on a flat feature (a slide takes its line or plane
//!   from those neighbours, so they must keep to it). Real corners and
//!   ridges of CAD-like models (angles between faces sharper than that) stay put. The test is
//!   on floating-point normals: it only picks which vertices may move; the exact classification
//!   of [`super::features`] is not touched.
//! - **Quadric error** ([`Quadric`]): Q(x) = Σ_f (n_f·(x − p_f))², the sum of squared distances
//!   to the planes (lines) of the vertex's input facets, a convex quadratic; 0 at the input
//!   position.
//! - **Distance** ([`distance_to_facets`]): the distance from a point to the union of the
//!   vertex's input facets, an upper bound of its distance to the whole input surface; the
//!   acceptance test of a curved move and the run's report use it.

use super::Mesh;

/// Boundary vertices whose input facets' outward normals differ by more than this angle
/// (degrees; any two of them) are real corners or ridges and never leave the surface, whatever
/// the tolerance. 45° is mmg's default ridge angle.
pub const SMOOTH_SURFACE_ANGLE_DEG: f64 = 45.0;

/// One input boundary facet around a vertex: its nodes' input coordinates (a segment in 2D, a
/// triangle in 3D; the first D rows of `p`) and its outward unit normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Facet<const D: usize> {
    /// The facet's nodes (sorted; unused entries `u32::MAX`).
    pub nodes: [u32; 3],
    /// Input coordinates of the facet's D nodes.
    pub p: [[f64; D]; D],
    /// Outward unit normal.
    pub n: [f64; D],
}

/// The quadric error of a vertex, Q(y) = yᵀAy − 2b·y + c = Σ_f (n_f·y − δ_f)², in whatever
/// frame it was built for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quadric<const D: usize> {
    /// Σ n nᵀ (symmetric, positive semi-definite).
    pub a: [[f64; D]; D],
    /// Σ δ n.
    pub b: [f64; D],
    /// Σ δ².
    pub c: f64,
}

impl<const D: usize> Quadric<D> {
    /// The quadric of `facets` in the frame y = (x − origin) / h.
    pub fn local(facets: &[Facet<D>], origin: &[f64; D], h: f64) -> Quadric<D> {
        let mut q = Quadric { a: [[0.0; D]; D], b: [0.0; D], c: 0.0 };
        for f in facets {
            let mut delta = 0.0;
            for i in 0..D {
                delta += f.n[i] * (f.p[0][i] - origin[i]);
            }
            delta /= h;
            for i in 0..D {
                for j in 0..D {
                    q.a[i][j] += f.n[i] * f.n[j];
                }
                q.b[i] += delta * f.n[i];
            }
            q.c += delta * delta;
        }
        q
    }

    /// Q(y).
    pub fn value(&self, y: &[f64; D]) -> f64 {
        let mut s = self.c;
        for i in 0..D {
            let mut ay = 0.0;
            for j in 0..D {
                ay += self.a[i][j] * y[j];
            }
            s += y[i] * ay - 2.0 * self.b[i] * y[i];
        }
        s
    }

    /// ∇Q(y) / 2 = Ay − b.
    pub fn half_grad(&self, y: &[f64; D]) -> [f64; D] {
        let mut g = [0.0; D];
        for i in 0..D {
            g[i] = -self.b[i];
            for j in 0..D {
                g[i] += self.a[i][j] * y[j];
            }
        }
        g
    }
}

/// The input coordinates of a mesh, copied when a run starts, and the input facets of the
/// vertices that will be placed under the surface bound ([`InputSurface::cache_facets`]).
#[derive(Clone, Debug)]
pub struct InputSurface {
    dim: usize,
    coords: Vec<f64>,
    cache: FacetCache,
}

/// The facets of some vertices, as [`InputSurface::facets_of_into`] finds them: `slot[v]`
/// (`u32::MAX`: none cached) indexes `offsets`, whose consecutive entries bound the vertex's
/// facets in `nodes` and, `dim · (dim + 1)` numbers each (the D nodes' coordinates, then the
/// normal), in `data`.
#[derive(Clone, Debug, Default)]
struct FacetCache {
    slot: Vec<u32>,
    offsets: Vec<u32>,
    nodes: Vec<[u32; 3]>,
    data: Vec<f64>,
}

impl InputSurface {
    /// Freezes the current coordinates of `mesh` as the input surface.
    pub fn new(mesh: &Mesh) -> InputSurface {
        InputSurface { dim: mesh.dim(), coords: mesh.coords().to_vec(), cache: FacetCache::default() }
    }

    /// Finds the input facets of every vertex flagged in `which` once, for the whole run:
    /// [`Self::facets_of_into`] then copies them (the same facets in the same order: they
    /// depend only on the frozen coordinates and on the cells, which a run never changes)
    /// instead of searching the star's facets on every placement. `mesh` must be the mesh
    /// the surface was frozen from, with its cells unchanged.
    pub fn cache_facets(&mut self, mesh: &Mesh, which: &[bool]) {
        match self.dim {
            2 => self.cache_facets_of::<2>(mesh, which),
            3 => self.cache_facets_of::<3>(mesh, which),
            _ => {}
        }
    }

    fn cache_facets_of<const D: usize>(&mut self, mesh: &Mesh, which: &[bool]) {
        let mut cache =
            FacetCache { slot: vec![u32::MAX; mesh.n_vertices()], offsets: vec![0], ..Default::default() };
        let (mut keys, mut facets) = (Vec::new(), Vec::new());
        for v in (0..mesh.n_vertices().min(which.len())).filter(|&v| which[v]) {
            self.facets_of_into::<D>(mesh, v, &mut keys, &mut facets);
            cache.slot[v] = (cache.offsets.len() - 1) as u32;
            for f in &facets {
                cache.nodes.push(f.nodes);
                for row in &f.p {
                    cache.data.extend_from_slice(row);
                }
                cache.data.extend_from_slice(&f.n);
            }
            cache.offsets.push(cache.nodes.len() as u32);
        }
        self.cache = cache;
    }

    /// The cached facets of `v` into `out`, when [`Self::cache_facets`] found them.
    fn cached_facets_into<const D: usize>(&self, v: usize, out: &mut Vec<Facet<D>>) -> bool {
        let c = &self.cache;
        let Some(&s) = c.slot.get(v).filter(|&&s| s != u32::MAX) else {
            return false;
        };
        let (lo, hi) = (c.offsets[s as usize] as usize, c.offsets[s as usize + 1] as usize);
        let per = D * (D + 1);
        for (k, nodes) in c.nodes[lo..hi].iter().enumerate() {
            let d = &c.data[(lo + k) * per..(lo + k + 1) * per];
            let mut f = Facet { nodes: *nodes, p: [[0.0; D]; D], n: [0.0; D] };
            for (i, row) in f.p.iter_mut().enumerate() {
                row.copy_from_slice(&d[i * D..(i + 1) * D]);
            }
            f.n.copy_from_slice(&d[D * D..]);
            out.push(f);
        }
        true
    }

    fn point<const D: usize>(&self, v: usize) -> [f64; D] {
        crate::geom::point::<D>(&self.coords, v)
    }

    /// The input position of vertex `v` (where its quadric error is 0).
    pub fn input_point<const D: usize>(&self, v: usize) -> [f64; D] {
        self.point::<D>(v)
    }

    /// The input boundary facets around `v` (empty unless the mesh is planar, D = 2, or
    /// tetrahedral, D = 3), in a fixed order.
    pub fn facets_of<const D: usize>(&self, mesh: &Mesh, v: usize) -> Vec<Facet<D>> {
        let mut out = Vec::new();
        self.facets_of_into(mesh, v, &mut Vec::new(), &mut out);
        out
    }

    /// [`Self::facets_of`] into `out`, with `keys` as scratch (no allocation once both have
    /// grown to the largest star).
    pub fn facets_of_into<const D: usize>(
        &self,
        mesh: &Mesh,
        v: usize,
        keys: &mut Vec<([u32; 3], u32)>,
        out: &mut Vec<Facet<D>>,
    ) {
        out.clear();
        keys.clear();
        if self.dim != D || !(D == 2 || D == 3) || !mesh.is_boundary(v) || self.cached_facets_into(v, out) {
            return;
        }
        // (sorted facet nodes, opposite node) of every facet of the star containing v.
        for &c in mesh.cells_of(v) {
            let nodes = mesh.cell(c as usize);
            if nodes.len() != D + 1 {
                keys.clear();
                return;
            }
            for &w in nodes {
                if w as usize == v {
                    continue;
                }
                let mut key = [u32::MAX; 3];
                for (k, &u) in nodes.iter().filter(|&&u| u != w).enumerate() {
                    key[k] = u;
                }
                key[..D].sort_unstable();
                keys.push((key, w));
            }
        }
        keys.sort_unstable();
        let mut i = 0;
        while i < keys.len() {
            let mut j = i + 1;
            while j < keys.len() && keys[j].0 == keys[i].0 {
                j += 1;
            }
            if j - i == 1 {
                let (key, w) = keys[i];
                let mut p = [[0.0; D]; D];
                for k in 0..D {
                    p[k] = self.point::<D>(key[k] as usize);
                }
                if let Some(n) = outward_normal(&p, &self.point::<D>(w as usize)) {
                    out.push(Facet { nodes: key, p, n });
                }
            }
            i = j;
        }
    }

    /// Whether boundary vertex `v` may leave the surface under a tolerance (see the module docs).
    pub fn curved(&self, mesh: &Mesh, v: usize) -> bool {
        self.curved_in(mesh, v, &mut FacetScratch::default())
    }

    /// [`Self::curved`] with reused storage (no allocation once it has grown).
    pub fn curved_in(&self, mesh: &Mesh, v: usize, scratch: &mut FacetScratch) -> bool {
        if mesh.vertex_kind(v) != super::VertexKind::Corner || mesh.is_held(v) || mesh.cells_of(v).is_empty()
        {
            return false;
        }
        let FacetScratch { keys, f2, f3 } = scratch;
        // Whether `u` is a node of one of the boundary facets around `v`.
        let (smooth, shares): (bool, &dyn Fn(u32) -> bool) = match self.dim {
            2 => {
                self.facets_of_into::<2>(mesh, v, keys, f2);
                (smooth_enough(f2, 2), &|u| f2.iter().any(|f| f.nodes.contains(&u)))
            }
            3 => {
                self.facets_of_into::<3>(mesh, v, keys, f3);
                (smooth_enough(f3, 0), &|u| f3.iter().any(|f| f.nodes.contains(&u)))
            }
            _ => return false,
        };
        // Next to a vertex that slides on a flat feature, a vertex stays: the slide takes its
        // line or plane from its neighbours, which must keep to it.
        let next_to_slide = || {
            mesh.cells_of(v)
                .iter()
                .flat_map(|&c| mesh.cell(c as usize).iter())
                .any(|&u| u as usize != v && mesh.can_slide(u as usize) && shares(u))
        };
        smooth && !next_to_slide()
    }

    /// Distance from `x` to the input facets around `v` (+inf when it has none).
    pub fn distance<const D: usize>(&self, mesh: &Mesh, v: usize, x: &[f64; D]) -> f64 {
        distance_to_facets(x, &self.facets_of::<D>(mesh, v))
    }

    /// [`Self::distance`] with reused storage (no allocation once it has grown).
    pub fn distance_in<const D: usize>(
        &self,
        mesh: &Mesh,
        v: usize,
        x: &[f64; D],
        keys: &mut Vec<([u32; 3], u32)>,
        facets: &mut Vec<Facet<D>>,
    ) -> f64 {
        self.facets_of_into::<D>(mesh, v, keys, facets);
        distance_to_facets(x, facets)
    }
}

/// Reusable storage of [`InputSurface::curved_in`]: the facet keys of a star and its boundary
/// facets in 2D and 3D.
#[derive(Clone, Debug, Default)]
pub struct FacetScratch {
    /// (sorted facet nodes, opposite node) of the star's facets through the vertex.
    pub keys: Vec<([u32; 3], u32)>,
    /// Boundary facets of a planar star.
    pub f2: Vec<Facet<2>>,
    /// Boundary facets of a tetrahedral star.
    pub f3: Vec<Facet<3>>,
}

/// Every pair of facet normals within [`SMOOTH_SURFACE_ANGLE_DEG`]; `count` > 0 demands exactly
/// that many facets.
fn smooth_enough<const D: usize>(facets: &[Facet<D>], count: usize) -> bool {
    if facets.is_empty() || (count > 0 && facets.len() != count) {
        return false;
    }
    let cos_max = SMOOTH_SURFACE_ANGLE_DEG.to_radians().cos();
    facets
        .iter()
        .enumerate()
        .all(|(i, f)| facets[i + 1..].iter().all(|g| (0..D).map(|k| f.n[k] * g.n[k]).sum::<f64>() >= cos_max))
}

/// The unit normal of the facet `p` (D nodes) pointing away from `opp`; `None` when degenerate.
fn outward_normal<const D: usize>(p: &[[f64; D]; D], opp: &[f64; D]) -> Option<[f64; D]> {
    let mut n = [0.0; D];
    match D {
        2 => {
            let e = [p[1][0] - p[0][0], p[1][1] - p[0][1]];
            n[0] = e[1];
            n[1] = -e[0];
        }
        3 => {
            let a = [p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]];
            let b = [p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]];
            n[0] = a[1] * b[2] - a[2] * b[1];
            n[1] = a[2] * b[0] - a[0] * b[2];
            n[2] = a[0] * b[1] - a[1] * b[0];
        }
        _ => return None,
    }
    let len = n.iter().map(|c| c * c).sum::<f64>().sqrt();
    if !(len > 0.0 && len.is_finite()) {
        return None;
    }
    let side: f64 = (0..D).map(|i| n[i] * (opp[i] - p[0][i])).sum();
    let s = if side > 0.0 { -1.0 / len } else { 1.0 / len };
    for c in &mut n {
        *c *= s;
    }
    Some(n)
}

/// Distance from `x` to the union of `facets` (+inf when empty).
pub fn distance_to_facets<const D: usize>(x: &[f64; D], facets: &[Facet<D>]) -> f64 {
    facets.iter().map(|f| distance_to_simplex(x, &f.p)).fold(f64::INFINITY, f64::min)
}

/// Distance from `x` to the segment (D = 2) or triangle (D = 3) with nodes `p`.
fn distance_to_simplex<const D: usize>(x: &[f64; D], p: &[[f64; D]; D]) -> f64 {
    let sub = |a: &[f64; D], b: &[f64; D]| -> [f64; D] {
        let mut r = [0.0; D];
        for i in 0..D {
            r[i] = a[i] - b[i];
        }
        r
    };
    let dot = |a: &[f64; D], b: &[f64; D]| -> f64 { (0..D).map(|i| a[i] * b[i]).sum() };
    let seg = |a: &[f64; D], b: &[f64; D]| -> f64 {
        let e = sub(b, a);
        let ee = dot(&e, &e);
        let t = if ee > 0.0 { (dot(&sub(x, a), &e) / ee).clamp(0.0, 1.0) } else { 0.0 };
        let mut q = *a;
        for i in 0..D {
            q[i] += t * e[i];
        }
        let d = sub(x, &q);
        dot(&d, &d).sqrt()
    };
    if D == 2 {
        return seg(&p[0], &p[1]);
    }
    // Triangle: the closest point of its plane when it falls inside (barycentric
    // coordinates from the Gram system), else the closest point of an edge.
    let (e1, e2, w) = (sub(&p[1], &p[0]), sub(&p[2], &p[0]), sub(x, &p[0]));
    let (a11, a12, a22) = (dot(&e1, &e1), dot(&e1, &e2), dot(&e2, &e2));
    let (r1, r2) = (dot(&w, &e1), dot(&w, &e2));
    let det = a11 * a22 - a12 * a12;
    if det > 0.0 {
        let s = (r1 * a22 - r2 * a12) / det;
        let t = (r2 * a11 - r1 * a12) / det;
        if s >= 0.0 && t >= 0.0 && s + t <= 1.0 {
            let mut d = w;
            for i in 0..D {
                d[i] -= s * e1[i] + t * e2[i];
            }
            return dot(&d, &d).sqrt();
        }
    }
    seg(&p[0], &p[1]).min(seg(&p[1], &p[2])).min(seg(&p[0], &p[2]))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cached facets are those the search finds, in the same order, for the cached
    /// vertices, and the others are still searched (planar and tetrahedral meshes with curved
    /// sides).
    #[test]
    fn cached_facets_are_the_searched_ones() {
        use crate::mesh::generate::{bulged_cube, bulged_square};
        fn check<const D: usize>(m: &Mesh) {
            let s0 = InputSurface::new(m);
            // Every other boundary vertex cached.
            let which: Vec<bool> = (0..m.n_vertices()).map(|v| m.is_boundary(v) && v % 2 == 0).collect();
            assert!(which.iter().filter(|&&w| w).count() > 4);
            let mut s = s0.clone();
            s.cache_facets(m, &which);
            let (mut keys, mut a, mut b) = (Vec::new(), Vec::new(), Vec::new());
            for v in 0..m.n_vertices() {
                s0.facets_of_into::<D>(m, v, &mut keys, &mut a);
                s.facets_of_into::<D>(m, v, &mut keys, &mut b);
                assert_eq!(a, b, "vertex {v}");
                assert_eq!(!a.is_empty(), m.is_boundary(v), "vertex {v}");
            }
        }
        check::<2>(&bulged_square(6, 0.2, 3));
        check::<3>(&bulged_cube(3, 0.12, 5));
    }

    #[test]
    fn distance_to_a_triangle() {
        let p = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        assert!((distance_to_simplex(&[0.25, 0.25, 0.5], &p) - 0.5).abs() < 1e-15);
        // Beyond the hypotenuse: its closest point (0.5, 0.5, 0).
        assert!((distance_to_simplex(&[1.0, 1.0, 0.0], &p) - 0.5f64.sqrt()).abs() < 1e-15);
        assert!((distance_to_simplex(&[-1.0, 0.0, 0.0], &p) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn quadric_is_the_sum_of_squared_plane_distances() {
        let f = |n: [f64; 3], p: [f64; 3]| {
            let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            Facet { nodes: [0, 1, 2], p: [p, p, p], n: [n[0] / l, n[1] / l, n[2] / l] }
        };
        let fs = [f([0.0, 0.0, 1.0], [0.0, 0.0, 1.0]), f([1.0, 1.0, 0.0], [1.0, 0.0, 0.0])];
        let (o, h) = ([0.5, -0.5, 2.0], 2.0);
        let q = Quadric::local(&fs, &o, h);
        let y = [0.3, -0.7, 0.2];
        let x = [o[0] + h * y[0], o[1] + h * y[1], o[2] + h * y[2]];
        let want: f64 =
            fs.iter().map(|f| ((0..3).map(|i| f.n[i] * (x[i] - f.p[0][i])).sum::<f64>() / h).powi(2)).sum();
        assert!((q.value(&y) - want).abs() < 1e-14);
    }
}
