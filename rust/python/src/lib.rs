//! granstab._core: the PyO3 face of granstab-core. Argument conversion,
//! error mapping and GIL release only; the physics lives in the core crate.
//! Python callers (python/granstab/) normalize arrays before calling here.

use granstab_core::contacts::contacts_from_indices;
use granstab_core::jacobian::{Linearization, Order};
use granstab_core::state::Particles;
#[cfg(feature = "bench")]
use granstab_core::system::Motion;
use granstab_core::{
    build, frictional, law_names, CoreError, Damping, DynSystem, Factorization, FireParams, FireState, LeBox,
    ModelSpec, Options, Ordering, RelaxReport, SparseCholesky, SparseLu, State,
};
use numpy::ndarray::{Array1, Array2, ShapeBuilder};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayDyn, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArrayDyn};
use pyo3::import_exception;
use pyo3::prelude::*;
use pyo3::types::PyDict;

mod lebox;

// The exception classes are granstab's own (python/granstab/errors.py), so
// Python code catches one class whether the fault is found in Python or here.
import_exception!(granstab.errors, InvalidInput);
import_exception!(granstab.errors, SimulationError);
import_exception!(granstab.errors, SingularMatrixError);

pub(crate) fn to_py(e: CoreError) -> PyErr {
    match e {
        CoreError::InvalidInput { .. } => InvalidInput::new_err(e.to_string()),
        CoreError::Unstable { .. } => SimulationError::new_err(e.to_string()),
        CoreError::Singular { .. } => SingularMatrixError::new_err(e.to_string()),
    }
}

/// Rows of K columns of a 2-d array (the number of rows is the core's to check).
pub(crate) fn rows<const K: usize>(a: &PyReadonlyArray2<f64>, field: &str) -> PyResult<Vec<[f64; K]>> {
    let v = a.as_array();
    if v.shape()[1] != K {
        return Err(InvalidInput::new_err(format!(
            "{field}: expected shape (n, {K}), got {:?}",
            v.shape()
        )));
    }
    Ok(v.outer_iter().map(|r| std::array::from_fn(|k| r[k])).collect())
}

fn matrix<'py, const K: usize>(py: Python<'py>, v: Vec<[f64; K]>, cols: usize) -> Bound<'py, PyArray2<f64>> {
    let n = v.len();
    let flat: Vec<f64> = v.into_iter().flat_map(|r| r.into_iter().take(cols)).collect();
    Array2::from_shape_vec((n, cols), flat)
        .expect("shape matches")
        .into_pyarray(py)
}

fn report<'py>(py: Python<'py>, r: RelaxReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("converged", r.converged)?;
    d.set_item("iterations", r.iterations)?;
    d.set_item("max_force", r.max_force)?;
    d.set_item("dt", r.dt)?;
    Ok(d)
}

/// The contact model, as a dict of laws' names and constants.
#[derive(FromPyObject)]
#[pyo3(from_item_all)]
struct ModelArgs {
    normal: String,
    tangential: String,
    tangential_stiffness: String,
    mu: f64,
    kn: f64,
    kt: f64,
    truncate_history: bool,
}

impl ModelArgs {
    fn spec(&self) -> PyResult<ModelSpec> {
        ModelSpec::from_names(
            &self.normal,
            &self.tangential_stiffness,
            &self.tangential,
            self.mu,
            self.kn,
            self.kt,
            self.truncate_history,
        )
        .map_err(to_py)
    }
}

type ContactArrays<'py> = (
    PyReadonlyArray1<'py, i64>,
    PyReadonlyArray1<'py, i64>,
    PyReadonlyArray1<'py, f64>,
);

/// A CSR matrix as numpy arrays: (data, indices, indptr, nrows).
type CsrArrays<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<i32>>,
    Bound<'py, PyArray1<i32>>,
    usize,
);

/// A packing under one contact model (see granstab.Packing for the documented face).
#[pyclass(module = "granstab._core")]
struct Core {
    sys: Box<dyn DynSystem>,
}

#[pymethods]
impl Core {
    /// Keyword arguments only, in groups: the model (a dict), the particles,
    /// the box, the contacts' history (i, j, tau) with their sliding flags
    /// as stored (None: from |tau| / t*) and the options.
    #[new]
    #[pyo3(signature = (*, model, positions, angles, velocities, angular_velocities, radii, masses, inertia_factor, box_side, gamma, contacts, sliding=None, images=None, skin=None, threads=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        model: ModelArgs,
        positions: PyReadonlyArray2<f64>,
        angles: PyReadonlyArray1<f64>,
        velocities: PyReadonlyArray2<f64>,
        angular_velocities: PyReadonlyArray1<f64>,
        radii: PyReadonlyArray1<f64>,
        masses: PyReadonlyArray1<f64>,
        inertia_factor: f64,
        box_side: f64,
        gamma: f64,
        contacts: ContactArrays<'_>,
        sliding: Option<PyReadonlyArray1<bool>>,
        images: Option<PyReadonlyArray2<i64>>,
        skin: Option<f64>,
        threads: Option<usize>,
    ) -> PyResult<Self> {
        let spec = model.spec()?;
        let particles = Particles {
            positions: rows(&positions, "positions")?,
            angles: angles.as_array().to_vec(),
            velocities: rows(&velocities, "velocities")?,
            angular_velocities: angular_velocities.as_array().to_vec(),
            radii: radii.as_array().to_vec(),
            masses: masses.as_array().to_vec(),
            inertia_factor,
        };
        let state = State::from_particles(particles, LeBox::new(box_side, gamma)).map_err(to_py)?;
        let (ci, cj, ctau) = contacts;
        let contacts = contacts_from_indices(
            &ci.as_array().to_vec(),
            &cj.as_array().to_vec(),
            &ctau.as_array().to_vec(),
            state.n(),
        )
        .map_err(to_py)?;
        let sliding = sliding.map(|a| a.as_array().to_vec());
        let images = images.map(|a| lebox::image_rows(&a, state.n())).transpose()?;
        let default = Options::default();
        let options = Options {
            skin: skin.unwrap_or(default.skin),
            threads: threads.unwrap_or(default.threads),
        };
        let sys = py
            .detach(|| {
                let mut sys = build(&spec, state, options)?;
                if let Some(images) = &images {
                    sys.add_images(images)?;
                }
                if !contacts.is_empty() {
                    sys.restore_history(&contacts, sliding.as_deref())?;
                }
                Ok(sys)
            })
            .map_err(to_py)?;
        Ok(Core { sys })
    }

    #[getter]
    fn n(&self) -> usize {
        self.sys.n()
    }
    #[getter]
    fn gamma(&self) -> f64 {
        self.sys.state().bx.gamma
    }
    #[getter]
    fn box_side(&self) -> f64 {
        self.sys.state().bx.l
    }
    #[getter]
    fn frictional(&self) -> bool {
        self.sys.frictional()
    }
    #[getter]
    fn rebuilds(&self) -> u64 {
        self.sys.rebuilds()
    }
    #[getter]
    fn skin(&self) -> f64 {
        self.sys.options().skin
    }

    /// (N, 2) positions, as they moved: wrapped + nx a1 + ny a2.
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix(py, self.sys.unwrapped_positions(), 2)
    }
    /// (N, 2) positions in the primary cell [0, L)^2, as the core stores them.
    fn wrapped_positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix(py, self.sys.state().positions(), 2)
    }
    /// (N, 2) int64 image counts (nx, ny) of the wrapped positions.
    fn images<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        lebox::image_array(py, self.sys.images())
    }
    fn angles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.sys.state().angles().into_pyarray(py)
    }
    fn velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix(py, self.sys.state().velocities(), 2)
    }
    fn angular_velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.sys.state().angular_velocities().into_pyarray(py)
    }
    fn radii<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.sys.state().radius.clone().into_pyarray(py)
    }
    fn masses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.sys.state().mass.clone().into_pyarray(py)
    }

    fn set_velocities(&mut self, velocities: PyReadonlyArray2<f64>, omegas: PyReadonlyArray1<f64>) -> PyResult<()> {
        let vxy: Vec<[f64; 2]> = rows(&velocities, "velocities")?;
        let omega = omegas.as_array().to_vec();
        if omega.len() != vxy.len() {
            return Err(InvalidInput::new_err(format!(
                "angular_velocities: {} values for {} velocities",
                omega.len(),
                vxy.len()
            )));
        }
        let v = State::generalized(&vxy, &omega, &self.sys.state().radius);
        self.sys.set_velocities(v).map_err(to_py)
    }

    /// (N, 3) generalized forces (F_x, F_y, T / sigma).
    fn forces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix(py, self.sys.forces().to_vec(), 3)
    }
    fn max_force(&self) -> f64 {
        self.sys.max_force()
    }

    /// Overlapping pairs as arrays: i, j, tau, fn, ft, delta, tstar, sliding.
    fn contacts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let rows = self.sys.contact_rows();
        let d = PyDict::new(py);
        d.set_item(
            "i",
            rows.iter().map(|r| r.i as i64).collect::<Vec<_>>().into_pyarray(py),
        )?;
        d.set_item(
            "j",
            rows.iter().map(|r| r.j as i64).collect::<Vec<_>>().into_pyarray(py),
        )?;
        d.set_item("tau", rows.iter().map(|r| r.tau).collect::<Vec<_>>().into_pyarray(py))?;
        d.set_item("fn", rows.iter().map(|r| r.fn_).collect::<Vec<_>>().into_pyarray(py))?;
        d.set_item("ft", rows.iter().map(|r| r.ft).collect::<Vec<_>>().into_pyarray(py))?;
        d.set_item(
            "delta",
            rows.iter().map(|r| r.delta).collect::<Vec<_>>().into_pyarray(py),
        )?;
        d.set_item(
            "tstar",
            rows.iter().map(|r| r.tstar).collect::<Vec<_>>().into_pyarray(py),
        )?;
        d.set_item(
            "sliding",
            rows.iter().map(|r| r.sliding).collect::<Vec<_>>().into_pyarray(py),
        )?;
        Ok(d)
    }

    fn shear(&mut self, py: Python<'_>, dgamma: f64) -> PyResult<()> {
        let sys = &mut self.sys;
        py.detach(|| sys.shear(dgamma)).map_err(to_py)
    }

    /// Move by dq (N, 3) in generalized coordinates (x, y, sigma theta).
    fn displace(&mut self, py: Python<'_>, dq: PyReadonlyArray2<f64>, dgamma: f64) -> PyResult<()> {
        let dq: Vec<[f64; 3]> = rows(&dq, "dq")?;
        let sys = &mut self.sys;
        py.detach(|| sys.displace(&dq, dgamma)).map_err(to_py)
    }

    /// Forces after a trial displacement dq (N, 3) (history advanced), the state untouched.
    fn trial_forces<'py>(
        &self,
        py: Python<'py>,
        dq: PyReadonlyArray2<f64>,
        dgamma: f64,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let dq: Vec<[f64; 3]> = rows(&dq, "dq")?;
        let f = self.sys.trial_forces(&dq, dgamma).map_err(to_py)?;
        Ok(matrix(py, f, 3))
    }

    /// Velocity Verlet for nsteps; eta None = Newtonian.
    #[pyo3(signature = (nsteps, dt, eta=None, eta_rot=None))]
    fn run(&mut self, py: Python<'_>, nsteps: u64, dt: f64, eta: Option<f64>, eta_rot: Option<f64>) -> PyResult<()> {
        let damping = eta.map(|e| Damping {
            translation: e,
            rotation: eta_rot.unwrap_or(e),
        });
        let sys = &mut self.sys;
        py.detach(|| sys.run_dynamics(nsteps, dt, damping)).map_err(to_py)
    }

    /// FIRE 2.0; params: any field of fire_defaults() (the core's defaults).
    #[pyo3(signature = (tol, max_iter, dt=None, **params))]
    fn relax_fire<'py>(
        &mut self,
        py: Python<'py>,
        tol: f64,
        max_iter: u64,
        dt: Option<f64>,
        params: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let mut p = FireParams {
            dt,
            tol,
            max_iter,
            ..FireParams::default()
        };
        if let Some(params) = params {
            for (key, value) in params.iter() {
                set_fire_param(&mut p, &key.extract::<String>()?, &value)?;
            }
        }
        let sys = &mut self.sys;
        let r = py.detach(|| sys.fire(&p)).map_err(to_py)?;
        report(py, r)
    }

    /// FIRE for at most max_iter steps from `state` (a dict that an earlier
    /// call returned; None: from the start), velocities kept at both ends:
    /// pieces of a run take the same steps as the whole (default parameters).
    /// Returns (report, state).
    #[pyo3(signature = (tol, max_iter, state=None))]
    fn fire_resume<'py>(
        &mut self,
        py: Python<'py>,
        tol: f64,
        max_iter: u64,
        state: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
        let p = FireParams {
            tol,
            max_iter,
            ..FireParams::default()
        };
        let resume = state.map(fire_state_from).transpose()?;
        let sys = &mut self.sys;
        let (r, s) = py.detach(|| sys.fire_resume(&p, resume)).map_err(to_py)?;
        Ok((report(py, r)?, fire_state_dict(py, &s)?))
    }

    #[pyo3(signature = (tol, max_steps, eta, eta_rot, dt=None))]
    fn relax_damped<'py>(
        &mut self,
        py: Python<'py>,
        tol: f64,
        max_steps: u64,
        eta: f64,
        eta_rot: f64,
        dt: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let d = Damping {
            translation: eta,
            rotation: eta_rot,
        };
        let sys = &mut self.sys;
        let r = py.detach(|| sys.relax_damped(tol, max_steps, dt, d)).map_err(to_py)?;
        report(py, r)
    }

    /// CSR triple (data, indices, indptr, nrows) of K, or D with dynamical=True,
    /// of the linearization "exact" (default) or "paper".
    #[pyo3(signature = (order, dynamical, linearization = "exact"))]
    fn stiffness_matrix<'py>(
        &self,
        py: Python<'py>,
        order: &str,
        dynamical: bool,
        linearization: &str,
    ) -> PyResult<CsrArrays<'py>> {
        let linearization: Linearization = linearization.parse().map_err(to_py)?;
        let order = match order {
            "particle" => Order::Particle,
            "paper" => Order::Paper,
            o => {
                return Err(InvalidInput::new_err(format!(
                    "order: unknown {o:?} (use 'particle' or 'paper')"
                )))
            }
        };
        let sys = &self.sys;
        let csr = py
            .detach(|| sys.stiffness_matrix_with(order, dynamical, linearization))
            .map_err(to_py)?;
        Ok((
            csr.data.into_pyarray(py),
            csr.indices.into_pyarray(py),
            csr.indptr.into_pyarray(py),
            csr.nrows,
        ))
    }

    /// Cauchy stress (tension positive) from contact forces, 2 x 2.
    fn stress<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let s = self.sys.stress();
        Array2::from_shape_vec((2, 2), vec![s[0][0], s[0][1], s[1][0], s[1][1]])
            .expect("2x2")
            .into_pyarray(py)
    }
    fn pressure(&self) -> f64 {
        self.sys.pressure()
    }
    fn particle_pressure<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.sys.particle_pressure().into_pyarray(py)
    }
    fn contact_numbers<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        self.sys
            .contact_numbers()
            .into_iter()
            .map(|z| z as i64)
            .collect::<Vec<_>>()
            .into_pyarray(py)
    }
    fn sliding_contacts(&self) -> usize {
        self.sys.sliding_contacts()
    }
    fn kinetic_energy(&self) -> f64 {
        self.sys.kinetic_energy()
    }
    fn normal_energy(&self) -> f64 {
        self.sys.normal_energy()
    }
    fn default_dt(&self, fraction: f64) -> f64 {
        self.sys.default_dt(fraction)
    }
    /// Benchmark hook (cargo feature "bench"): seconds per force + history
    /// evaluation (zero motion, so the state is unchanged), timed inside Rust.
    #[cfg(feature = "bench")]
    fn _time_forces(&mut self, py: Python<'_>, repeats: u32) -> PyResult<f64> {
        let sys = &mut self.sys;
        py.detach(|| {
            let zero = vec![[0.0; 3]; sys.n()];
            let start = std::time::Instant::now();
            for _ in 0..repeats.max(1) {
                sys.evaluate(Some(Motion { dq: &zero, dgamma: 0.0 }))?;
            }
            Ok(start.elapsed().as_secs_f64() / repeats.max(1) as f64)
        })
        .map_err(to_py)
    }

    /// Benchmark hook (cargo feature "bench"): seconds per assembly of K (CSR, particle order).
    #[cfg(feature = "bench")]
    fn _time_stiffness(&self, py: Python<'_>, repeats: u32) -> PyResult<f64> {
        let sys = &self.sys;
        py.detach(|| {
            let start = std::time::Instant::now();
            for _ in 0..repeats.max(1) {
                std::hint::black_box(sys.stiffness_matrix(Order::Particle, false)?);
            }
            Ok(start.elapsed().as_secs_f64() / repeats.max(1) as f64)
        })
        .map_err(to_py)
    }

    fn __copy__(&self) -> Self {
        Core { sys: self.sys.clone() }
    }
}

/// LU factors of a square sparse matrix given as CSR arrays (see granstab.linalg.factorize).
#[pyclass(module = "granstab._core", frozen)]
struct SparseLU {
    lu: SparseLu,
}

fn contiguous<'a, T: numpy::Element>(a: &'a PyReadonlyArray1<'_, T>, field: &str) -> PyResult<&'a [T]> {
    a.as_slice()
        .map_err(|_| InvalidInput::new_err(format!("{field}: expected a contiguous 1-d array")))
}

#[pymethods]
impl SparseLU {
    #[new]
    #[pyo3(signature = (data, indices, indptr, n, ordering=None))]
    fn new(
        py: Python<'_>,
        data: PyReadonlyArray1<f64>,
        indices: PyReadonlyArray1<i64>,
        indptr: PyReadonlyArray1<i64>,
        n: usize,
        ordering: Option<&str>,
    ) -> PyResult<Self> {
        let ordering = ordering
            .map_or(Ok(Ordering::default()), Ordering::parse)
            .map_err(to_py)?;
        let (data, indices, indptr) = (
            contiguous(&data, "data")?,
            contiguous(&indices, "indices")?,
            contiguous(&indptr, "indptr")?,
        );
        let lu = py
            .detach(|| SparseLu::from_csr(n, indptr, indices, data, ordering))
            .map_err(to_py)?;
        Ok(SparseLU { lu })
    }

    /// x with A x = b, for b of shape (n,) or (n, k).
    fn solve<'py>(&self, py: Python<'py>, b: PyReadonlyArrayDyn<'py, f64>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let n = self.lu.n();
        let v = b.as_array();
        let (nrhs, mut x): (usize, Vec<f64>) = match v.shape() {
            [rows] if *rows == n => (1, v.iter().copied().collect()),
            // column-major: each right-hand side contiguous
            [rows, k] if *rows == n => (*k, v.t().iter().copied().collect()),
            s => {
                return Err(InvalidInput::new_err(format!(
                    "b: expected shape ({n},) or ({n}, k), got {s:?}"
                )))
            }
        };
        let lu = &self.lu;
        py.detach(|| lu.solve_in_place(&mut x, nrhs)).map_err(to_py)?;
        Ok(if v.ndim() == 1 {
            Array1::from_vec(x).into_dyn().into_pyarray(py)
        } else {
            Array2::from_shape_vec((n, nrhs).f(), x)
                .expect("shape matches")
                .into_dyn()
                .into_pyarray(py)
        })
    }

    #[getter]
    fn n(&self) -> usize {
        self.lu.n()
    }
    #[getter]
    fn ordering(&self) -> &'static str {
        self.lu.ordering().name()
    }
    /// Nonzeros of L and U: exact for 'amd', an upper bound for 'colamd' (see nnz_exact).
    #[getter]
    fn nnz_factors(&self) -> usize {
        self.lu.nnz_factors()
    }
    #[getter]
    fn nnz_exact(&self) -> bool {
        self.lu.nnz_exact()
    }
}

/// Cholesky factors L L^T of a symmetric positive definite sparse matrix
/// (see granstab.jamming); made by `sparse_cholesky`.
#[pyclass(module = "granstab._core", frozen, name = "SparseCholesky")]
struct PySparseCholesky {
    llt: SparseCholesky,
}

/// The Cholesky factors of the symmetric matrix given as CSR arrays (both
/// triangles), or None when it is not positive definite.
#[pyfunction]
fn sparse_cholesky(
    py: Python<'_>,
    data: PyReadonlyArray1<f64>,
    indices: PyReadonlyArray1<i64>,
    indptr: PyReadonlyArray1<i64>,
    n: usize,
) -> PyResult<Option<PySparseCholesky>> {
    let (data, indices, indptr) = (
        contiguous(&data, "data")?,
        contiguous(&indices, "indices")?,
        contiguous(&indptr, "indptr")?,
    );
    match py
        .detach(|| SparseCholesky::from_csr(n, indptr, indices, data))
        .map_err(to_py)?
    {
        Factorization::Factors(llt) => Ok(Some(PySparseCholesky { llt })),
        Factorization::NotPositiveDefinite { .. } => Ok(None),
    }
}

#[pymethods]
impl PySparseCholesky {
    /// x with A x = b, for b of shape (n,).
    fn solve<'py>(&self, py: Python<'py>, b: PyReadonlyArray1<'py, f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.llt.n();
        let mut x = b.as_array().to_vec();
        if x.len() != n {
            return Err(InvalidInput::new_err(format!(
                "b: expected shape ({n},), got ({},)",
                x.len()
            )));
        }
        let llt = &self.llt;
        py.detach(|| llt.solve_in_place(&mut x, 1)).map_err(to_py)?;
        Ok(x.into_pyarray(py))
    }
    #[getter]
    fn n(&self) -> usize {
        self.llt.n()
    }
    /// Nonzeros of L (lower triangle, diagonal included).
    #[getter]
    fn nnz_factor(&self) -> usize {
        self.llt.nnz_factor()
    }
}

/// A FIRE state as the dict `fire_resume` returns.
fn fire_state_dict<'py>(py: Python<'py>, s: &FireState) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("dt", s.dt)?;
    d.set_item("dt_max", s.dt_max)?;
    d.set_item("dt_min", s.dt_min)?;
    d.set_item("alpha", s.alpha)?;
    d.set_item("since_negative", s.since_negative)?;
    d.set_item("iterations", s.iterations)?;
    Ok(d)
}

fn fire_state_from(d: &Bound<'_, PyDict>) -> PyResult<FireState> {
    let get = |key: &str| -> PyResult<Bound<'_, PyAny>> {
        d.get_item(key)?
            .ok_or_else(|| InvalidInput::new_err(format!("state: missing {key:?} (pass what fire_resume returned)")))
    };
    Ok(FireState {
        dt: get("dt")?.extract()?,
        dt_max: get("dt_max")?.extract()?,
        dt_min: get("dt_min")?.extract()?,
        alpha: get("alpha")?.extract()?,
        since_negative: get("since_negative")?.extract()?,
        iterations: get("iterations")?.extract()?,
    })
}

/// The fields of FireParams a caller may set, in the order `fire_defaults`
/// lists them: the one list the setter, the defaults and the message read
/// (`$then!(field, ...)`).
macro_rules! fire_fields {
    ($then:ident) => {
        $then!(
            abc,
            max_step,
            dt_max_factor,
            dt_min_factor,
            n_delay,
            f_inc,
            f_dec,
            alpha0,
            f_alpha
        )
    };
}

/// Set one FIRE parameter by name.
fn set_fire_param(p: &mut FireParams, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
    macro_rules! set {
        ($($field:ident),*) => {
            match key {
                $(stringify!($field) => p.$field = value.extract()?,)*
                other => {
                    return Err(InvalidInput::new_err(format!(
                        "relax: unknown FIRE parameter {other:?} (use one of {:?})",
                        [$(stringify!($field)),*]
                    )))
                }
            }
        };
    }
    fire_fields!(set);
    Ok(())
}

/// The core's FIRE defaults (FireParams::default()), by parameter name.
#[pyfunction]
fn fire_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let p = FireParams::default();
    let d = PyDict::new(py);
    macro_rules! put {
        ($($field:ident),*) => {
            $(d.set_item(stringify!($field), p.$field)?;)*
        };
    }
    fire_fields!(put);
    Ok(d)
}

/// The fill-reducing orders of SparseLU by name, the default first.
#[pyfunction]
fn lu_orderings() -> Vec<&'static str> {
    Ordering::ALL.map(Ordering::name).to_vec()
}

/// Whether the tangential law `tangential` with coefficient mu is a frictional scene (the core's rule).
#[pyfunction(name = "frictional")]
fn py_frictional(tangential: &str, mu: f64) -> PyResult<bool> {
    Ok(frictional(tangential.parse().map_err(to_py)?, mu))
}

/// The names of the contact laws per slot: normal, tangential_stiffness, tangential.
#[pyfunction(name = "law_names")]
fn py_law_names(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    for (slot, names) in law_names() {
        d.set_item(slot, names)?;
    }
    Ok(d)
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(lebox::min_image, m)?)?;
    m.add_function(wrap_pyfunction!(fire_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(py_law_names, m)?)?;
    m.add_function(wrap_pyfunction!(py_frictional, m)?)?;
    m.add_function(wrap_pyfunction!(lu_orderings, m)?)?;
    m.add_function(wrap_pyfunction!(lebox::wrap, m)?)?;
    m.add_function(wrap_pyfunction!(lebox::unwrap, m)?)?;
    m.add_function(wrap_pyfunction!(lebox::reduced_gamma, m)?)?;
    m.add_class::<Core>()?;
    m.add_class::<SparseLU>()?;
    m.add_class::<PySparseCholesky>()?;
    m.add_function(wrap_pyfunction!(sparse_cholesky, m)?)?;
    m.add("DYNAMICS_DT_FRACTION", granstab_core::integrate::DYNAMICS_DT_FRACTION)?;
    m.add("FIRE_DT_FRACTION", granstab_core::integrate::FIRE_DT_FRACTION)?;
    Ok(())
}
