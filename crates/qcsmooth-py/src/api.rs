//! The `Mesh` class and module-level functions of `qcsmooth._core`.

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use qcsmooth_core::criteria::planar::place::{place_vertex_with, PlaceOptions, Solver};
use qcsmooth_core::criteria::spatial::place::place_simplex_vertex;
use qcsmooth_core::criteria::weber::place_weber_vertex;
use qcsmooth_core::criteria::{cell_badness, Spec};
use qcsmooth_core::mesh::frame::PlaneFrame;
use qcsmooth_core::mesh::{cell_validity, BuildOptions, CellKind, Diagnostics, Mesh, Validity};
use qcsmooth_core::options::{self, Method, SmoothOptions};
use qcsmooth_core::quality::{mesh_measure, Measure};
use qcsmooth_core::smooth::colour::{
    colour_blocks as core_colour_blocks, colour_key as core_colour_key, Colouring,
};
use qcsmooth_core::smooth::partition::{Collective, Partition};
use qcsmooth_core::smooth::{smooth, smooth_partitioned, SmoothReport, SweepStats};

use crate::convert::{bool_mask, conn_flat, points_flat, to_points};
use crate::error::{to_py, IndexRangeError, InvalidOptionError, UnsupportedCellError};

/// A validated mesh: planar triangles/quads (2 or 3 input coordinates) or tetrahedra.
#[pyclass(name = "Mesh", module = "qcsmooth._core")]
pub struct PyMesh {
    mesh: Mesh,
    frame: Option<PlaneFrame>,
    original: Vec<f64>,
    input_dim: usize,
    diag: Diagnostics,
}

fn diag_dict<'py>(py: Python<'py>, d: &Diagnostics) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("n_components", d.n_components)?;
    out.set_item("reoriented_components", d.reoriented_components)?;
    out.set_item("reoriented_cells", d.reoriented_cells)?;
    out.set_item("duplicates", d.duplicates.clone())?;
    out.set_item("degenerate", d.degenerate.clone())?;
    out.set_item("inverted", d.inverted.clone())?;
    out.set_item("n_boundary_vertices", d.n_boundary_vertices)?;
    let kinds = PyDict::new(py);
    for (k, n) in qcsmooth_core::mesh::VertexKind::ALL.iter().zip(d.vertex_kinds) {
        kinds.set_item(k.name(), n)?;
    }
    out.set_item("vertex_kinds", kinds)?;
    Ok(out)
}

fn sweep_dict<'py>(py: Python<'py>, s: &SweepStats) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("sweep", s.sweep)?;
    out.set_item("moved", s.moved)?;
    out.set_item("visited", s.visited)?;
    out.set_item("max_move", s.max_move)?;
    out.set_item("worst", s.worst)?;
    Ok(out)
}

fn report_dict<'py>(py: Python<'py>, r: &SmoothReport) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    let sweeps = PyList::empty(py);
    for s in &r.sweeps {
        sweeps.append(sweep_dict(py, s)?)?;
    }
    out.set_item("sweeps", sweeps)?;
    out.set_item("stop", r.stop.name())?;
    out.set_item("worst_before", r.worst_before)?;
    out.set_item("judged_by", r.judged_by.clone())?;
    out.set_item("on_margin", r.on_margin.clone())?;
    out.set_item("approximate", r.approximate)?;
    if let Some(d) = &r.domain {
        let dom = PyDict::new(py);
        dom.set_item("measure_before", d.measure_before)?;
        dom.set_item("measure_after", d.measure_after)?;
        dom.set_item("curved_vertices", d.curved_vertices)?;
        dom.set_item("max_surface_distance", d.max_surface_distance)?;
        dom.set_item("max_surface_distance_rel", d.max_surface_distance_rel)?;
        out.set_item("domain", dom)?;
    }
    out.set_item("local", r.local)?;
    out.set_item("joint", r.joint)?;
    Ok(out)
}

impl PyMesh {
    /// `place_vertex` for `min-total-edge-length` (any dimension): x, x_opt, t_before / t (the
    /// vertex's edge-length sum now and at x), moved, verified, active_halfspaces (indices
    /// into the star's cells, in `cells_of` order), mu (their multipliers, local frame),
    /// lower_bound (the certificate's bound of the sum).
    fn place_weber<'py>(&self, py: Python<'py>, v: usize, spec: &Spec) -> PyResult<Bound<'py, PyDict>> {
        let p = py.detach(|| place_weber_vertex(&self.mesh, v, spec)).map_err(to_py)?;
        let back = |x: &[f64]| -> Vec<f64> {
            match &self.frame {
                Some(f) if x.len() == 2 => f.point_to_space([x[0], x[1]]).to_vec(),
                _ => x.to_vec(),
            }
        };
        let d = PyDict::new(py);
        d.set_item("x", back(&p.x))?;
        d.set_item("x_opt", back(&p.x_opt))?;
        d.set_item("t_before", p.before)?;
        d.set_item("t", p.after)?;
        d.set_item("moved", p.moved)?;
        d.set_item("verified", p.verified)?;
        d.set_item("local", false)?;
        d.set_item("active_halfspaces", p.active.to_vec())?;
        d.set_item("mu", p.mu.to_vec())?;
        d.set_item("lower_bound", p.lower_bound)?;
        Ok(d)
    }

    /// `place_vertex` on a simplex mesh of dimension D ≥ 3: the same keys as in the plane.
    fn place_simplex_vertex<'py, const D: usize>(
        &self,
        py: Python<'py>,
        v: usize,
        spec: &Spec,
        opts: &PlaceOptions,
    ) -> PyResult<Bound<'py, PyDict>> {
        let p = py.detach(|| place_simplex_vertex::<D>(&self.mesh, v, spec, opts)).map_err(to_py)?;
        let d = PyDict::new(py);
        d.set_item("x", p.x.to_vec())?;
        d.set_item("t", p.t)?;
        d.set_item("t_before", p.t_before)?;
        d.set_item("t_opt", p.t_opt)?;
        d.set_item("x_opt", p.x_opt.to_vec())?;
        d.set_item("status", p.status.name())?;
        d.set_item("on_margin", p.on_margin)?;
        d.set_item("verified", p.verified)?;
        d.set_item("approximate", p.approximate)?;
        d.set_item("local", p.local)?;
        let pieces = PyList::empty(py);
        for (cell, crit, role) in &p.basis_pieces {
            pieces.append((*cell, crit.name(), format!("{role:?}")))?;
        }
        d.set_item("basis_pieces", pieces)?;
        d.set_item("lambda", p.lambda.to_vec())?;
        d.set_item("active_halfspaces", p.active_halfspaces.to_vec())?;
        d.set_item("mu", p.mu.to_vec())?;
        d.set_item("pivots", p.pivots)?;
        d.set_item("moved_by", p.moved_by)?;
        Ok(d)
    }
}

/// The core's options from the keywords of `smooth`.
#[allow(clippy::too_many_arguments)]
fn smooth_options(
    method: &str,
    measure: Option<String>,
    criterion: Option<Vec<(String, f64)>>,
    sweeps: usize,
    tol: f64,
    only_below: Option<f64>,
    seed: u64,
    boundary: &str,
    surface_tolerance: Option<f64>,
    threads: usize,
    joint: usize,
) -> PyResult<SmoothOptions> {
    let boundary = options::Boundary::from_name(boundary).ok_or_else(|| {
        InvalidOptionError::new_err(format!("unknown boundary '{boundary}' (known: fixed, slide)"))
    })?;
    let method = Method::from_name(method).ok_or_else(|| {
        InvalidOptionError::new_err(format!(
            "unknown method '{method}' (known: laplace, smart-laplace, optimal, combined)"
        ))
    })?;
    Ok(SmoothOptions {
        method,
        measure,
        criterion: criterion.unwrap_or_default(),
        sweeps,
        tol,
        only_below,
        seed,
        boundary,
        surface_tolerance,
        threads,
        joint,
    })
}

/// Calls the Python progress callback (if any) after a sweep, with the GIL; `false` stops the
/// run (the callback said so, raised, or Ctrl-C arrived: the exception is kept in `py_err`).
fn progress_call(progress: Option<&Py<PyAny>>, s: &SweepStats, py_err: &mut Option<PyErr>) -> bool {
    Python::attach(|py| {
        if let Err(e) = py.check_signals() {
            *py_err = Some(e);
            return false;
        }
        if let Some(p) = progress {
            let arg = match sweep_dict(py, s) {
                Ok(d) => d,
                Err(e) => {
                    *py_err = Some(e);
                    return false;
                }
            };
            match p.call1(py, (arg,)) {
                Ok(r) => {
                    let r = r.bind(py);
                    if !r.is_none() && !r.is_truthy().unwrap_or(true) {
                        return false;
                    }
                }
                Err(e) => {
                    *py_err = Some(e);
                    return false;
                }
            }
        }
        true
    })
}

/// The collective operations of a distributed run, performed by a Python object (mpi4py
/// underneath); a Python exception is kept in `err` and ends the run.
struct PyCollective<'a> {
    comm: &'a Py<PyAny>,
    err: &'a mut Option<PyErr>,
}

impl PyCollective<'_> {
    /// Calls `method(array, *extra)` and copies the returned array (of `out.len()` values)
    /// into `out`.
    fn call<T: numpy::Element + Copy>(
        &mut self,
        method: &str,
        head: Option<usize>,
        data: &[T],
        shape: Option<[usize; 2]>,
        out: &mut [T],
    ) -> qcsmooth_core::Result<()> {
        let comm = self.comm;
        let r: PyResult<()> = Python::attach(|py| {
            let a = PyArray1::from_slice(py, data);
            let a = match shape {
                Some(s) => a.reshape(s)?.into_any(),
                None => a.into_any(),
            };
            let res = match head {
                Some(c) => comm.call_method1(py, method, (c, a))?,
                None => comm.call_method1(py, method, (a,))?,
            };
            let np = py.import("numpy")?;
            let flat = np.call_method1("ravel", (res.bind(py),))?;
            let flat: PyReadonlyArray1<'_, T> = flat.extract().map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err(format!(
                    "comm.{method} returned an array of another dtype than it was given"
                ))
            })?;
            let got = flat.as_slice()?;
            if got.len() != out.len() {
                return Err(pyo3::exceptions::PyValueError::new_err(format!(
                    "comm.{method} returned {} values, {} expected",
                    got.len(),
                    out.len()
                )));
            }
            out.copy_from_slice(got);
            Ok(())
        });
        r.map_err(|e| {
            let msg = e.to_string();
            *self.err = Some(e);
            qcsmooth_core::Error::Collective(msg)
        })
    }
}

impl Collective for PyCollective<'_> {
    fn max_f64(&mut self, xs: &mut [f64]) -> qcsmooth_core::Result<()> {
        let d = xs.to_vec();
        self.call("allreduce_max", None, &d, None, xs)
    }
    fn sum_u64(&mut self, xs: &mut [u64]) -> qcsmooth_core::Result<()> {
        let d = xs.to_vec();
        self.call("allreduce_sum", None, &d, None, xs)
    }
    fn sum_f64(&mut self, xs: &mut [f64]) -> qcsmooth_core::Result<()> {
        let d = xs.to_vec();
        self.call("allreduce_sum_f64", None, &d, None, xs)
    }
    fn exchange(
        &mut self,
        colour: usize,
        width: usize,
        send: &[f64],
        recv: &mut [f64],
    ) -> qcsmooth_core::Result<()> {
        self.call("exchange", Some(colour), send, Some([send.len() / width.max(1), width]), recv)
    }
    fn allgather_u64(&mut self, mine: &[u64]) -> qcsmooth_core::Result<Vec<u64>> {
        let comm = self.comm;
        let r: PyResult<Vec<u64>> = Python::attach(|py| {
            let a = PyArray1::from_slice(py, mine);
            let res = comm.call_method1(py, "allgather_u64", (a,))?;
            let np = py.import("numpy")?;
            let flat = np.call_method1("ravel", (res.bind(py),))?;
            let flat: PyReadonlyArray1<'_, u64> = flat.extract().map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err(
                    "comm.allgather_u64 returned an array of another dtype than uint64",
                )
            })?;
            Ok(flat.as_slice()?.to_vec())
        });
        r.map_err(|e| {
            let msg = e.to_string();
            *self.err = Some(e);
            qcsmooth_core::Error::Collective(msg)
        })
    }
}

#[pymethods]
impl PyMesh {
    /// Builds and validates a mesh.
    ///
    /// points : (n, 2|3) float64; blocks : list of (kind, (m, k) int array) with kind in
    /// "triangle", "quad", "tetra"; fixed : (n,) bool or None (extra fixed vertices; the
    /// boundary is always fixed); allow_inverted : keep going when the input has inverted
    /// cells (they and their vertices are left alone); regions : (m,) uint32 or None, the
    /// region of each cell in block order (the facets between two regions are kept like the
    /// boundary: their vertices slide only within flat parts of them).
    #[new]
    #[pyo3(signature = (points, blocks, fixed=None, allow_inverted=false, regions=None))]
    fn new(
        py: Python<'_>,
        points: PyReadonlyArray2<'_, f64>,
        blocks: &Bound<'_, PyAny>,
        fixed: Option<PyReadonlyArray1<'_, bool>>,
        allow_inverted: bool,
        regions: Option<PyReadonlyArray1<'_, u32>>,
    ) -> PyResult<Self> {
        let (original, input_dim) = points_flat(&points)?;
        let n = original.len() / input_dim;
        let mut conns: Vec<(CellKind, Vec<i64>)> = Vec::new();
        for item in blocks.try_iter()? {
            let item = item?;
            let tup = item.cast::<PyTuple>().map_err(|_| {
                InvalidOptionError::new_err("blocks must be a list of (kind, connectivity) pairs")
            })?;
            if tup.len() != 2 {
                return Err(InvalidOptionError::new_err(
                    "blocks must be a list of (kind, connectivity) pairs",
                ));
            }
            let name: String = tup.get_item(0)?.extract()?;
            let kind = CellKind::from_name(&name).ok_or_else(|| {
                UnsupportedCellError::new_err(format!(
                    "unsupported cell type '{name}' (supported: triangle, quad, tetra, simplex4, simplex5, simplex6)"
                ))
            })?;
            let conn = conn_flat(&tup.get_item(1)?, kind.n_nodes(), &name)?;
            conns.push((kind, conn));
        }
        let fixed = bool_mask(fixed, n)?;
        let regions: Vec<u32> = regions.map(|r| r.as_array().iter().copied().collect()).unwrap_or_default();
        let any_tet = conns.iter().any(|(k, _)| *k == CellKind::Tetra);
        let any_planar = conns.iter().any(|(k, _)| *k != CellKind::Tetra);
        if any_tet && any_planar {
            return Err(UnsupportedCellError::new_err(
                "a mesh cannot mix tetrahedra with triangles or quads (pass lower-dimensional cells separately)",
            ));
        }
        py.detach(|| {
            let (frame, coords, dim) = if input_dim == 3 && !any_tet {
                // The plane is the cells' plane: a vertex used by no cell (never moved, written
                // back bit for bit) does not make the mesh non-planar.
                let mut used = vec![false; n];
                for (_, conn) in &conns {
                    for &u in conn {
                        if u >= 0 && (u as usize) < n {
                            used[u as usize] = true;
                        }
                    }
                }
                let f = if used.iter().all(|&u| u) || !used.iter().any(|&u| u) {
                    PlaneFrame::detect(&original)?
                } else {
                    let ids: Vec<usize> = (0..n).filter(|&i| used[i]).collect();
                    let in_cells: Vec<f64> =
                        ids.iter().flat_map(|&i| original[3 * i..3 * i + 3].iter().copied()).collect();
                    // Errors name the vertices by their ids in the input.
                    PlaneFrame::detect(&in_cells).map_err(|e| match e {
                        qcsmooth_core::Error::NonFinite { vertex } => {
                            qcsmooth_core::Error::NonFinite { vertex: ids[vertex] }
                        }
                        qcsmooth_core::Error::CoordinateRange(m) if m.contains("has a coordinate beyond") => {
                            let i = ids.iter().copied().find(|&i| {
                                original[3 * i..3 * i + 3]
                                    .iter()
                                    .any(|x| x.abs() > qcsmooth_core::mesh::MAX_COORD)
                            });
                            qcsmooth_core::Error::CoordinateRange(format!(
                                "vertex {} has a coordinate beyond +-{:e}; scale the mesh",
                                i.unwrap_or(0),
                                qcsmooth_core::mesh::MAX_COORD
                            ))
                        }
                        e => e,
                    })?
                };
                let c = f.to_plane(&original);
                (Some(f), c, 2)
            } else {
                (None, original.clone(), input_dim)
            };
            let refs: Vec<(CellKind, &[i64])> = conns.iter().map(|(k, c)| (*k, c.as_slice())).collect();
            let opts = BuildOptions { allow_inverted, fixed, regions };
            let (mesh, diag) = Mesh::build(dim, coords, &refs, &opts)?;
            Ok(PyMesh { mesh, frame, original, input_dim, diag })
        })
        .map_err(to_py)
    }

    /// Number of vertices.
    #[getter]
    fn n_vertices(&self) -> usize {
        self.mesh.n_vertices()
    }
    /// Number of cells.
    #[getter]
    fn n_cells(&self) -> usize {
        self.mesh.n_cells()
    }
    /// Working dimension (2 for planar meshes, 3 for tetrahedra).
    #[getter]
    fn dim(&self) -> usize {
        self.mesh.dim()
    }
    /// Number of coordinates per input point.
    #[getter]
    fn input_dim(&self) -> usize {
        self.input_dim
    }
    /// Cell kinds present.
    #[getter]
    fn kinds(&self) -> Vec<&'static str> {
        self.mesh.kinds_present().iter().map(|k| k.name()).collect()
    }
    /// What validation found: components, re-oriented cells, duplicates, degenerate and
    /// inverted cell ids, number of boundary vertices.
    #[getter]
    fn diagnostics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        diag_dict(py, &self.diag)
    }

    /// Current points, (n, input_dim) float64, in the input's frame (vertices that did not
    /// move keep their input coordinates bit for bit).
    fn points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        match &self.frame {
            Some(f) => to_points(py, &f.to_space(self.mesh.coords(), &self.original), 3),
            None => to_points(py, self.mesh.coords(), self.input_dim),
        }
    }

    /// Fixed flags, (n,) bool.
    fn fixed<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_slice(py, self.mesh.fixed_flags())
    }

    /// Held flags, (n,) bool: the vertices that never move, not even along a boundary feature
    /// (given fixed, of invalid cells, coincident boundary vertices, interface vertices off
    /// flat interfaces).
    fn held<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        let h: Vec<bool> = (0..self.mesh.n_vertices()).map(|v| self.mesh.is_held(v)).collect();
        PyArray1::from_vec(py, h)
    }

    /// Exact validity per cell, (n_cells,) int8: 0 valid, 1 degenerate, 2 inverted.
    fn validity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i8>> {
        let v: Vec<i8> = (0..self.mesh.n_cells())
            .map(|c| match cell_validity(&self.mesh, c) {
                Validity::Valid => 0,
                Validity::Degenerate => 1,
                Validity::Inverted => 2,
            })
            .collect();
        PyArray1::from_vec(py, v)
    }

    /// Per-cell values of a quality measure, (n_cells,) float64; NaN where the cell is not
    /// valid or the measure does not apply to its kind.
    fn quality<'py>(&self, py: Python<'py>, measure: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let m = Measure::from_name(measure)
            .ok_or_else(|| InvalidOptionError::new_err(format!("unknown measure '{measure}'")))?;
        let v = py.detach(|| mesh_measure(&self.mesh, m));
        Ok(PyArray1::from_vec(py, v))
    }

    /// Per-cell weighted badness of a criterion mixture, (n_cells,) float64, in the program's
    /// unit of t (lower is better; +inf for invalid cells). criterion : list of (name, weight).
    fn criterion_values<'py>(
        &self,
        py: Python<'py>,
        criterion: Vec<(String, f64)>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let spec = Spec::parse(&criterion, &self.mesh).map_err(to_py)?;
        let v: Vec<f64> =
            py.detach(|| (0..self.mesh.n_cells()).map(|c| cell_badness(&self.mesh, c, &spec)).collect());
        Ok(PyArray1::from_vec(py, v))
    }

    /// The globally optimal placement of free vertex `v` for a criterion mixture (nothing is
    /// moved): dict with x (the accepted position, the current one if the vertex stays), t and
    /// t_before (star worst badness there and now), t_opt and x_opt (the program's optimum),
    /// status, on_margin, verified, approximate, local (non-quasi-convex criterion, local method),
    /// basis, basis_pieces ((cell, criterion, role) per basis member), lambda,
    /// active_halfspaces, mu, pivots, moved_by.
    /// solver : "lp-type" (default), "reference" (seeded move-to-front) or "descent".
    /// For `min-total-edge-length` (a sum, its own solver) the keys are those of
    /// `place_weber` instead: x, x_opt, t_before, t, moved, verified, local,
    /// active_halfspaces, mu, lower_bound.
    #[pyo3(signature = (v, criterion, solver="lp-type", seed=options::DEFAULT_SEED))]
    fn place_vertex<'py>(
        &self,
        py: Python<'py>,
        v: &Bound<'py, PyAny>,
        criterion: Vec<(String, f64)>,
        solver: &str,
        seed: u64,
    ) -> PyResult<Bound<'py, PyDict>> {
        // Any integer is taken (a negative or a huge one raised OverflowError), and every
        // criterion gets the same message for a vertex that is not there.
        let n = self.mesh.n_vertices();
        let v = match v.extract::<i64>() {
            Ok(i) => usize::try_from(i).ok().filter(|&i| i < n),
            Err(_) if v.hasattr("__index__")? => None,
            Err(_) => {
                return Err(InvalidOptionError::new_err(format!(
                    "vertex must be an integer, got {}",
                    v.repr()?
                )))
            }
        }
        .ok_or_else(|| {
            InvalidOptionError::new_err(format!("vertex {v} does not exist (the mesh has {n} vertices)"))
        })?;
        let spec = Spec::parse(&criterion, &self.mesh).map_err(to_py)?;
        let solver = Solver::from_name(solver).ok_or_else(|| {
            InvalidOptionError::new_err(format!(
                "unknown solver '{solver}' (known: lp-type, reference, descent)"
            ))
        })?;
        let po = PlaceOptions { solver, seed };
        if spec.total_edge_length() {
            return self.place_weber(py, v, &spec);
        }
        match self.mesh.dim() {
            3 => return self.place_simplex_vertex::<3>(py, v, &spec, &po),
            4 => return self.place_simplex_vertex::<4>(py, v, &spec, &po),
            5 => return self.place_simplex_vertex::<5>(py, v, &spec, &po),
            6 => return self.place_simplex_vertex::<6>(py, v, &spec, &po),
            _ => {}
        }
        let p = py
            .detach(|| place_vertex_with(&self.mesh, v, &spec, &PlaceOptions { solver, seed }))
            .map_err(to_py)?;
        let back = |x: &[f64]| -> Vec<f64> {
            match &self.frame {
                Some(f) => f.point_to_space([x[0], x[1]]).to_vec(),
                None => x.to_vec(),
            }
        };
        let d = PyDict::new(py);
        d.set_item("x", back(&p.x))?;
        d.set_item("t", p.t)?;
        d.set_item("t_before", p.t_before)?;
        d.set_item("t_opt", p.t_opt)?;
        d.set_item("x_opt", back(&p.x_opt))?;
        d.set_item("status", p.status.name())?;
        d.set_item("on_margin", p.on_margin)?;
        d.set_item("verified", p.verified)?;
        d.set_item("approximate", p.approximate)?;
        d.set_item("local", p.local)?;
        let pieces = PyList::empty(py);
        for b in &p.basis_pieces {
            pieces.append((b.cell, b.criterion.name(), format!("{:?}", b.role)))?;
        }
        d.set_item("basis_pieces", pieces)?;
        d.set_item("basis", p.basis.to_vec())?;
        d.set_item("lambda", p.lambda.to_vec())?;
        d.set_item("active_halfspaces", p.active_halfspaces.to_vec())?;
        d.set_item("mu", p.mu.to_vec())?;
        d.set_item("pivots", p.pivots)?;
        d.set_item("moved_by", p.moved_by)?;
        Ok(d)
    }

    /// Smooths the mesh in place; returns the run's report as a dict. On any error, or
    /// Ctrl-C (KeyboardInterrupt), the coordinates are restored to what they were.
    /// `threads`: threads of the sweeps (0: one per core); the output does not depend on it.
    /// `joint`: how many joint steps may follow the sweeps (optimal and combined).
    #[pyo3(signature = (method="smart-laplace", measure=None, criterion=None, sweeps=options::DEFAULT_SWEEPS, tol=options::DEFAULT_TOL, only_below=None, seed=options::DEFAULT_SEED, progress=None, boundary="fixed", surface_tolerance=None, threads=0, joint=0))]
    #[allow(clippy::too_many_arguments)]
    fn smooth<'py>(
        &mut self,
        py: Python<'py>,
        method: &str,
        measure: Option<String>,
        criterion: Option<Vec<(String, f64)>>,
        sweeps: usize,
        tol: f64,
        only_below: Option<f64>,
        seed: u64,
        progress: Option<Py<PyAny>>,
        boundary: &str,
        surface_tolerance: Option<f64>,
        threads: usize,
        joint: usize,
    ) -> PyResult<Bound<'py, PyDict>> {
        let opts = smooth_options(
            method,
            measure,
            criterion,
            sweeps,
            tol,
            only_below,
            seed,
            boundary,
            surface_tolerance,
            threads,
            joint,
        )?;
        let saved = self.mesh.coords().to_vec();
        let mut py_err: Option<PyErr> = None;
        let mesh = &mut self.mesh;
        let result = py.detach(|| {
            let mut cb = |s: &SweepStats| progress_call(progress.as_ref(), s, &mut py_err);
            smooth(mesh, &opts, &mut cb)
        });
        match result {
            Ok(r) => report_dict(py, &r),
            Err(e) => {
                self.mesh.coords_mut().copy_from_slice(&saved);
                Err(py_err.unwrap_or_else(|| to_py(e)))
            }
        }
    }

    /// Smooths this mesh as one piece of a distributed mesh (see the core's
    /// `smooth::partition`): `comm` has methods `allreduce_max(float64 array)`,
    /// `allreduce_sum(uint64 array)`, `allreduce_sum_f64(float64 array)` (elementwise global
    /// reductions returning arrays of the same length), `allgather_u64(uint64 array)` (every
    /// rank's array concatenated in rank order) and `exchange(colour, values)` (the
    /// `(len(send[colour]), w)` float64 rows of the owned interface vertices of that colour
    /// in; the `(len(recv[colour]), w)` rows of the local copies out). `global_ids`, `owned`
    /// (per local vertex), `owned_cells`, `cell_ids` (per local cell: owned or not, its global
    /// id; increasing), `colours` (the global colouring,
    /// per local vertex), `send` and `recv` (one uint32 array of local ids per colour) describe
    /// the piece. The other keywords are those of `smooth`. Every process must call this with
    /// its piece and the same options.
    #[pyo3(signature = (comm, global_ids, owned, owned_cells, cell_ids, colours, send, recv, method="smart-laplace", measure=None, criterion=None, sweeps=options::DEFAULT_SWEEPS, tol=options::DEFAULT_TOL, only_below=None, seed=options::DEFAULT_SEED, progress=None, boundary="fixed", surface_tolerance=None, threads=0, joint=0))]
    #[allow(clippy::too_many_arguments)]
    fn smooth_partition<'py>(
        &mut self,
        py: Python<'py>,
        comm: Py<PyAny>,
        global_ids: PyReadonlyArray1<'_, u64>,
        owned: PyReadonlyArray1<'_, bool>,
        owned_cells: PyReadonlyArray1<'_, bool>,
        cell_ids: PyReadonlyArray1<'_, u64>,
        colours: PyReadonlyArray1<'_, u32>,
        send: Vec<PyReadonlyArray1<'_, u32>>,
        recv: Vec<PyReadonlyArray1<'_, u32>>,
        method: &str,
        measure: Option<String>,
        criterion: Option<Vec<(String, f64)>>,
        sweeps: usize,
        tol: f64,
        only_below: Option<f64>,
        seed: u64,
        progress: Option<Py<PyAny>>,
        boundary: &str,
        surface_tolerance: Option<f64>,
        threads: usize,
        joint: usize,
    ) -> PyResult<Bound<'py, PyDict>> {
        let opts = smooth_options(
            method,
            measure,
            criterion,
            sweeps,
            tol,
            only_below,
            seed,
            boundary,
            surface_tolerance,
            threads,
            joint,
        )?;
        let colour: Vec<u32> = colours.as_array().to_vec();
        let n_colours = send.len();
        if recv.len() != n_colours {
            return Err(InvalidOptionError::new_err(format!(
                "send has {n_colours} lists, recv {}: one per colour each",
                recv.len()
            )));
        }
        let part = Partition {
            global_ids: global_ids.as_array().to_vec(),
            owned: owned.as_array().to_vec(),
            owned_cells: owned_cells.as_array().to_vec(),
            cell_ids: cell_ids.as_array().to_vec(),
            colouring: Colouring { colour, n_colours },
            send: send.iter().map(|a| a.as_array().to_vec()).collect(),
            recv: recv.iter().map(|a| a.as_array().to_vec()).collect(),
        };
        let saved = self.mesh.coords().to_vec();
        let mut py_err: Option<PyErr> = None;
        let mut comm_err: Option<PyErr> = None;
        let mesh = &mut self.mesh;
        let result = py.detach(|| {
            let mut coll = PyCollective { comm: &comm, err: &mut comm_err };
            let mut cb = |s: &SweepStats| progress_call(progress.as_ref(), s, &mut py_err);
            smooth_partitioned(mesh, &opts, &part, &mut coll, &mut cb)
        });
        match result {
            Ok(r) => report_dict(py, &r),
            Err(e) => {
                self.mesh.coords_mut().copy_from_slice(&saved);
                Err(comm_err.or(py_err).unwrap_or_else(|| to_py(e)))
            }
        }
    }

    fn __repr__(&self) -> String {
        let kinds: Vec<&str> = self.mesh.kinds_present().iter().map(|k| k.name()).collect();
        format!(
            "Mesh({} vertices, {} cells: {}, {} free)",
            self.mesh.n_vertices(),
            self.mesh.n_cells(),
            kinds.join("+"),
            self.mesh.n_free()
        )
    }
}

/// The quality measures: list of dicts (name, kinds, higher_is_better, unit, description).
#[pyfunction]
fn measures(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    let out = PyList::empty(py);
    for m in Measure::all() {
        let d = PyDict::new(py);
        d.set_item("name", m.name())?;
        let kinds: Vec<&str> = [
            CellKind::Triangle,
            CellKind::Quad,
            CellKind::Tetra,
            CellKind::Simplex4,
            CellKind::Simplex5,
            CellKind::Simplex6,
        ]
        .into_iter()
        .filter(|k| m.applies_to(*k))
        .map(|k| k.name())
        .collect();
        d.set_item("kinds", kinds)?;
        d.set_item("higher_is_better", m.higher_is_better())?;
        d.set_item("unit", m.unit())?;
        d.set_item("description", m.description())?;
        out.append(d)?;
    }
    Ok(out)
}

/// The optimisation criteria: list of dicts (name, kinds, dim, quasi_convex, liftable, size,
/// unit, description).
#[pyfunction]
fn criteria(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    let out = PyList::empty(py);
    for c in qcsmooth_core::criteria::catalogue() {
        let d = PyDict::new(py);
        d.set_item("name", c.name)?;
        d.set_item("kinds", c.kinds.iter().map(|k| k.name()).collect::<Vec<_>>())?;
        d.set_item("dims", c.dims.clone())?;
        d.set_item("quasi_convex", c.quasi_convex)?;
        d.set_item("liftable", c.liftable)?;
        d.set_item("size", c.size)?;
        d.set_item("unit", c.unit)?;
        d.set_item("description", c.description)?;
        out.append(d)?;
    }
    Ok(out)
}

/// The colouring priority of each global vertex id (see the core's `smooth::colour`): the
/// sweeps' greedy colouring takes the vertices in increasing (key, id).
#[pyfunction]
fn colour_key<'py>(py: Python<'py>, global_ids: PyReadonlyArray1<'_, u64>) -> Bound<'py, PyArray1<u64>> {
    let k: Vec<u64> = global_ids.as_array().iter().map(|&g| core_colour_key(g)).collect();
    PyArray1::from_vec(py, k)
}

/// The sweeps' vertex colouring of the mesh with `n_vertices` vertices and cell `blocks`
/// (list of (kind, (m, k) int array)), the vertices with global ids `global_ids` (default:
/// their indices): (colours uint32 array, number of colours). The same as the colouring a
/// single-process run of that mesh uses.
#[pyfunction]
#[pyo3(signature = (n_vertices, blocks, global_ids=None))]
fn colour_vertices<'py>(
    py: Python<'py>,
    n_vertices: usize,
    blocks: &Bound<'_, PyAny>,
    global_ids: Option<PyReadonlyArray1<'_, u64>>,
) -> PyResult<(Bound<'py, PyArray1<u32>>, usize)> {
    let mut conns: Vec<(usize, Vec<i64>)> = Vec::new();
    for item in blocks.try_iter()? {
        let item = item?;
        let tup = item.cast::<PyTuple>().map_err(|_| {
            InvalidOptionError::new_err("blocks must be a list of (kind, connectivity) pairs")
        })?;
        let name: String = tup.get_item(0)?.extract()?;
        let kind = CellKind::from_name(&name)
            .ok_or_else(|| UnsupportedCellError::new_err(format!("unsupported cell type '{name}'")))?;
        let conn = conn_flat(&tup.get_item(1)?, kind.n_nodes(), &name)?;
        if let Some(&bad) = conn.iter().find(|&&u| u < 0 || u as usize >= n_vertices) {
            return Err(IndexRangeError::new_err(format!(
                "a {name} cell refers to vertex {bad}, but the mesh has {n_vertices} vertices"
            )));
        }
        conns.push((kind.n_nodes(), conn));
    }
    let gids: Option<Vec<u64>> = global_ids.map(|g| g.as_array().to_vec());
    if let Some(g) = &gids {
        if g.len() != n_vertices {
            return Err(InvalidOptionError::new_err(format!(
                "global_ids has {} entries, the mesh {n_vertices} vertices",
                g.len()
            )));
        }
    }
    let refs: Vec<(usize, &[i64])> = conns.iter().map(|(k, c)| (*k, c.as_slice())).collect();
    let col = py.detach(|| core_colour_blocks(n_vertices, &refs, gids.as_deref()));
    Ok((PyArray1::from_vec(py, col.colour), col.n_colours))
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMesh>()?;
    m.add_function(wrap_pyfunction!(colour_vertices, m)?)?;
    m.add_function(wrap_pyfunction!(colour_key, m)?)?;
    m.add_function(wrap_pyfunction!(measures, m)?)?;
    m.add_function(wrap_pyfunction!(criteria, m)?)?;
    Ok(())
}
