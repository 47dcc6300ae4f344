//! Options of a smoothing run. Every default is set once, here.

/// Smoothing method.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Plain Laplacian: each free vertex to the centroid of its neighbours (Gauss-Seidel).
    Laplace,
    /// Laplacian move accepted only if the star stays valid and its worst quality does not drop.
    SmartLaplace,
    /// Optimal placement: the global optimum of the star's quasi-convex program.
    Optimal,
    /// Smart Laplacian sweeps first, then optimal placement on the worst stars.
    Combined,
}

impl Method {
    /// Parses a CLI name.
    pub fn from_name(s: &str) -> Option<Method> {
        match s {
            "laplace" => Some(Method::Laplace),
            "smart-laplace" => Some(Method::SmartLaplace),
            "optimal" => Some(Method::Optimal),
            "combined" => Some(Method::Combined),
            _ => None,
        }
    }
    /// CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Method::Laplace => "laplace",
            Method::SmartLaplace => "smart-laplace",
            Method::Optimal => "optimal",
            Method::Combined => "combined",
        }
    }
}

/// What optimal placement may do with boundary vertices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Boundary {
    /// Every boundary vertex stays where it is.
    #[default]
    Fixed,
    /// Boundary vertices on flat features slide within them: along a straight segment of a
    /// planar mesh's boundary, within a flat facet or along a straight feature edge of a
    /// tetrahedral mesh's (the domain is unchanged; corners and held vertices never move).
    /// The Laplacian methods keep the boundary fixed.
    Slide,
}

impl Boundary {
    /// Parses a CLI name: `fixed`, `slide`.
    pub fn from_name(s: &str) -> Option<Boundary> {
        match s {
            "fixed" => Some(Boundary::Fixed),
            "slide" => Some(Boundary::Slide),
            _ => None,
        }
    }
    /// CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Boundary::Fixed => "fixed",
            Boundary::Slide => "slide",
        }
    }
}

/// Largest accepted surface tolerance ([`SmoothOptions::surface_tolerance`]), relative to the
/// local edge length.
pub const MAX_SURFACE_TOLERANCE: f64 = 0.5;

/// Default number of sweeps.
pub const DEFAULT_SWEEPS: usize = 20;
/// Default move tolerance, relative to the vertex's mean incident edge length.
pub const DEFAULT_TOL: f64 = 1e-6;
/// Default seed of every randomised step (the LP-type driver's reference permutation).
pub const DEFAULT_SEED: u64 = 0x5eed_0001;

/// The most joint steps a run may ask for ([`SmoothOptions::joint`]).
pub const MAX_JOINT: usize = 1000;

/// The most threads a run may ask for ([`SmoothOptions::threads`]): every one is an operating
/// system thread started for the run, and the output is the same for any number, so a larger
/// request can only cost time (100,000 threads take minutes to start on a tiny mesh).
pub const MAX_THREADS: usize = 1024;

/// Options of [`crate::smooth::smooth`].
#[derive(Clone, Debug, PartialEq)]
pub struct SmoothOptions {
    /// The method.
    pub method: Method,
    /// Quality measure judged by smart Laplacian (a [`crate::quality::Measure`] name); `None`
    /// picks the default: `min-angle` for planar meshes, `min-dihedral` for tetrahedra.
    pub measure: Option<String>,
    /// Weighted criteria for optimal placement, `(name, weight)`; empty picks the default
    /// (`min-angle` for planar meshes).
    pub criterion: Vec<(String, f64)>,
    /// Maximum number of sweeps.
    pub sweeps: usize,
    /// Stop when no vertex moved by more than `tol` times its mean incident edge length.
    pub tol: f64,
    /// Only smooth vertices whose star's worst quality is worse than this threshold, in the
    /// measure's (smart Laplacian) or criterion's (optimal, and both phases of combined)
    /// reporting unit: below it for measures where higher is better (`min-angle`, in degrees)
    /// and for `min-X` criteria, above it for `max-X` criteria, for lower-is-better measures
    /// and for mixtures (whose unit is their badness). `None` smooths every free vertex; plain
    /// Laplacian smoothing refuses a threshold.
    pub only_below: Option<f64>,
    /// Seed of the randomised steps.
    pub seed: u64,
    /// What optimal placement does with boundary vertices ([`Boundary`]).
    pub boundary: Boundary,
    /// Curved boundaries (needs [`Boundary::Slide`]): a boundary vertex on a smooth curved part
    /// of the boundary may leave the input surface by at most this much, relative to its
    /// frozen local edge length, bounded by its quadric error
    /// ([`crate::criteria::curved`]). `None`: curved boundaries stay.
    pub surface_tolerance: Option<f64>,
    /// Threads of the sweeps (0: one per core; at most [`MAX_THREADS`]). The output does not
    /// depend on it.
    pub threads: usize,
    /// Joint steps (`optimal` and `combined`): after the sweeps stop, up to this
    /// many times, the free interior vertices around the worst cells move together
    /// ([`crate::smooth::joint`]); each accepted batch is followed by a new pass of at most 5
    /// sweeps (at most `sweeps`). 0: none.
    pub joint: usize,
}

impl Default for SmoothOptions {
    fn default() -> Self {
        SmoothOptions {
            method: Method::SmartLaplace,
            measure: None,
            criterion: Vec::new(),
            sweeps: DEFAULT_SWEEPS,
            tol: DEFAULT_TOL,
            only_below: None,
            seed: DEFAULT_SEED,
            boundary: Boundary::Fixed,
            surface_tolerance: None,
            threads: 0,
            joint: 0,
        }
    }
}

impl SmoothOptions {
    /// Checks the option values that do not depend on the mesh (every driver calls this).
    pub fn validate(&self) -> crate::Result<()> {
        use crate::Error;
        if self.sweeps == 0 {
            return Err(Error::InvalidOption("sweeps must be at least 1".into()));
        }
        if !(self.tol >= 0.0) || !self.tol.is_finite() {
            return Err(Error::InvalidOption(format!("tol must be a finite number >= 0, got {}", self.tol)));
        }
        if self.threads > MAX_THREADS {
            return Err(Error::InvalidOption(format!(
                "threads must be at most {MAX_THREADS}, got {}",
                self.threads
            )));
        }
        if let Some(t) = self.only_below {
            if !t.is_finite() {
                return Err(Error::InvalidOption(format!("only_below must be finite, got {t}")));
            }
            if self.method == Method::Laplace {
                return Err(Error::InvalidOption(
                    "only_below applies to the smart-laplace, optimal and combined methods (plain Laplacian smoothing judges no quality)".into(),
                ));
            }
        }
        if let Some(eps) = self.surface_tolerance {
            if !(eps > 0.0 && eps <= MAX_SURFACE_TOLERANCE) {
                return Err(Error::InvalidOption(format!(
                    "surface tolerance must be in (0, {MAX_SURFACE_TOLERANCE}], got {eps}"
                )));
            }
            if self.boundary != Boundary::Slide {
                return Err(Error::InvalidOption(
                    "a surface tolerance needs the sliding boundary (boundary slide)".into(),
                ));
            }
        }
        if self.joint > 0 {
            if !matches!(self.method, Method::Optimal | Method::Combined) {
                return Err(Error::InvalidOption(
                    "joint steps apply to the optimal and combined methods".into(),
                ));
            }
            if self.only_below.is_some() {
                return Err(Error::InvalidOption("joint steps cannot be combined with only_below".into()));
            }
            if self.joint > MAX_JOINT {
                return Err(Error::InvalidOption(format!(
                    "joint must be at most {MAX_JOINT}, got {}",
                    self.joint
                )));
            }
        }
        Ok(())
    }
}
