//! `cmps.Simulation` (`cmps_core::scheme::any::AnySimulation` with an optional open particle file) and
//! `cmps.StepReport` (one `diagnostics.csv` row, `cmps_core::analysis::diagnostics::Diagnostics`).

use std::path::{Path, PathBuf};

use cmps_core::analysis::diagnostics::{Diagnostics, Value};
use cmps_core::io::ParticleFile;
use cmps_core::model::fields::{FIELDS, Values};
use cmps_core::scheme::any::AnySimulation;
use numpy::{AllowTypeChange, PyArray1, PyArrayLikeDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyAttributeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyTuple};

use crate::case::PyCase;
use crate::{CmpsError, case_error, guarded, to_py_err};

/// Name of the particle file `write_frame` writes in its directory (as the CLI does).
const PARTICLE_FILE: &str = "particles.vtkhdf";

/// A running simulation of a Case, in 2D or 3D. Particle arrays are copies: read them after a
/// step; set `velocities` to change the fluid's velocities.
#[pyclass(module = "cmps", name = "Simulation")]
pub struct PySimulation {
    simulation: AnySimulation,
    /// The particle file `write_frame` appends to, with its canonical path.
    frames: Option<(PathBuf, ParticleFile)>,
}

#[pymethods]
impl PySimulation {
    /// Builds the initial particles of `case` (fluid regions, walls, dummy layers). Raises
    /// CaseError if the case cannot be simulated (e.g. no fluid particle, particles outside the
    /// domain).
    #[new]
    fn new(py: Python<'_>, case: PyRef<'_, PyCase>) -> PyResult<Self> {
        let case = case.inner.clone();
        let simulation = py.detach(|| guarded(|| AnySimulation::new(&case)))?.map_err(|e| to_py_err(py, e))?;
        Ok(Self { simulation, frames: None })
    }

    /// Advances one time step (the GIL is released meanwhile) and returns its StepReport.
    /// Raises SolverError if the step fails.
    fn step(&mut self, py: Python<'_>) -> PyResult<StepReport> {
        let simulation = &mut self.simulation;
        let row = py.detach(|| guarded(|| simulation.step()))?.map_err(|e| to_py_err(py, e))?;
        Ok(StepReport { row, dimension: self.simulation.dimension() })
    }

    /// Steps until `until` seconds (default and at most `time.end` of the case) and returns the
    /// StepReport of the last step (of the current state if no step was needed). The GIL is
    /// released during each step, and Ctrl-C stops the run between steps. `callback(report)` is
    /// called after every `every` steps and after the last one; other Python code (including
    /// this simulation's properties) may run inside it, and returning False stops the run.
    /// Raises SolverError if a step fails.
    #[pyo3(signature = (until = None, callback = None, every = 100))]
    fn run(
        slf: &Bound<'_, Self>,
        until: Option<f64>,
        callback: Option<Bound<'_, PyAny>>,
        every: u64,
    ) -> PyResult<StepReport> {
        let py = slf.py();
        if every == 0 {
            return Err(PyValueError::new_err("every must be at least 1"));
        }
        if until.is_some_and(f64::is_nan) {
            return Err(PyValueError::new_err("until must be a number of seconds, got NaN"));
        }
        let mut steps = 0u64;
        loop {
            // The borrow is held for one step only, so the callback may use the simulation.
            let (report, done) = {
                let mut this = slf
                    .try_borrow_mut()
                    .map_err(|_| CmpsError::new_err("the simulation is in use (by another thread?)"))?;
                let until = until.unwrap_or(this.simulation.case().time.end);
                if this.simulation.reached(until) {
                    return Ok(this.report());
                }
                let simulation = &mut this.simulation;
                let row = py.detach(|| guarded(|| simulation.step()))?.map_err(|e| to_py_err(py, e))?;
                (StepReport { row, dimension: this.simulation.dimension() }, this.simulation.reached(until))
            };
            steps += 1;
            py.check_signals()?;
            if let Some(callback) = &callback
                && (steps.is_multiple_of(every) || done)
            {
                let answer = callback.call1((report.clone(),))?;
                if answer.is_instance_of::<PyBool>() && !answer.is_truthy()? {
                    return Ok(report);
                }
            }
            if done {
                return Ok(report);
            }
        }
    }

    /// The diagnostics of the last step (or of the initial state) as a dict with the columns
    /// of the CLI's diagnostics.csv as keys, in the same order.
    fn diagnostics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        diagnostics_dict(py, self.simulation.diagnostics(), self.simulation.dimension())
    }

    /// Appends the current state as one frame to `directory`/particles.vtkhdf (the CLI's VTKHDF
    /// layout; ParaView and VTK read it as a time series) and returns the file's path. The
    /// directory is created if needed. The first call for a directory replaces any file there
    /// (unless `append` is True and the file exists: frames are then added after its own);
    /// later calls for the same directory append to the file, which stays open until `close()`,
    /// a call for another directory, or the end of the simulation. Raises OutputError.
    #[pyo3(signature = (directory, append = false))]
    fn write_frame(&mut self, py: Python<'_>, directory: PathBuf, append: bool) -> PyResult<String> {
        let path = particle_file_path(py, &directory)?;
        if self.frames.as_ref().is_none_or(|(open, _)| *open != path) {
            // Close the previous file first: it may be the one being replaced.
            self.frames = None;
            let extra = self.simulation.extra_arrays();
            let open = || if append && path.exists() { ParticleFile::open_append(&path) } else { ParticleFile::create(&path, &extra) };
            let file = guarded(open)?.map_err(|e| to_py_err(py, e.into()))?;
            self.frames = Some((path.clone(), file));
        }
        if let Some((_, file)) = self.frames.as_mut() {
            let simulation = &self.simulation;
            py.detach(|| guarded(|| simulation.write_frame(file)))?.map_err(|e| to_py_err(py, e))?;
        }
        Ok(path.display().to_string())
    }

    /// Closes the particle file of `write_frame`, if one is open. Frames are flushed as they are
    /// written, but HDF5 locks a file open for writing: close it before reading it (e.g. with
    /// VTK) in this process or letting another Simulation write there.
    fn close(&mut self) {
        self.frames = None;
    }

    /// Simulated time [s].
    #[getter]
    fn time(&self) -> f64 {
        self.simulation.time()
    }

    /// Steps taken.
    #[getter]
    fn step_count(&self) -> u64 {
        self.simulation.step_count()
    }

    /// 2 or 3.
    #[getter]
    fn dimension(&self) -> usize {
        self.simulation.dimension()
    }

    /// Number of particles (fluid, wall and dummy); fluid leaving the domain is removed.
    #[getter]
    fn particle_count(&self) -> usize {
        self.simulation.particle_count()
    }

    fn __len__(&self) -> usize {
        self.simulation.particle_count()
    }

    /// Whether the simulated time has reached `time.end` of the case.
    #[getter]
    fn finished(&self) -> bool {
        self.simulation.reached(self.simulation.case().time.end)
    }

    /// The case being run.
    #[getter]
    fn case(&self) -> PyCase {
        PyCase { inner: self.simulation.case().clone() }
    }

    /// Positions [m], float64 array of shape (N, D) (a copy).
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "positions")
    }

    /// Velocities [m/s], float64 array of shape (N, D) (a copy). Setting it replaces the fluid
    /// velocities before the next step: the new array must have shape (N, D), finite values,
    /// and the current velocities of wall and dummy particles; CaseError otherwise.
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "velocities")
    }

    #[setter]
    fn set_velocities(&mut self, py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let (n, d) = (self.simulation.particle_count(), self.simulation.dimension());
        let array: PyArrayLikeDyn<'_, f64, AllowTypeChange> = value
            .extract()
            .map_err(|e| case_error(py, "velocities", format!("expected a float array of shape ({n}, {d}): {e}")))?;
        if array.shape() != [n, d] {
            return Err(case_error(py, "velocities", format!("expected an array of shape ({n}, {d}), got shape {:?}", array.shape())));
        }
        let flat: Vec<f64> = array.as_array().iter().copied().collect();
        guarded(|| self.simulation.set_velocities(&flat))?.map_err(|e| to_py_err(py, e))
    }

    /// Pressure [Pa] of the last solve, float64 array of shape (N,).
    #[getter]
    fn pressure<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "pressure")
    }

    /// Particle number density (at the last evaluation), float64 array of shape (N,).
    #[getter]
    fn number_density<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "number_density")
    }

    /// Particle kinds, uint8 array of shape (N,): KIND_FLUID, KIND_WALL or KIND_DUMMY.
    #[getter]
    fn kind<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "kind")
    }

    /// Whether each particle was on the free surface (p = 0) in the last solve, bool array of
    /// shape (N,).
    #[getter]
    fn free_surface<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "free_surface")
    }

    fn __repr__(&self) -> String {
        format!(
            "Simulation(case={:?}, dimension={}, particles={}, step_count={}, time={})",
            self.simulation.case().meta.name,
            self.simulation.dimension(),
            self.simulation.particle_count(),
            self.simulation.step_count(),
            self.simulation.time()
        )
    }
}

impl PySimulation {
    fn report(&self) -> StepReport {
        StepReport { row: self.simulation.diagnostics().clone(), dimension: self.simulation.dimension() }
    }

    /// A copy of the particle field whose accessor is `python`
    /// ([`Field::python`](cmps_core::model::fields::Field::python)), as NumPy gets it: a vector
    /// as an (N, D) float64 array, a scalar as (N,) float64, kinds as (N,) uint8 codes, flags as
    /// (N,) bool.
    fn field<'py>(&self, py: Python<'py>, python: &str) -> PyResult<Bound<'py, PyAny>> {
        let values = FIELDS.iter().find(|f| f.python == python).and_then(|f| self.simulation.field(f.name));
        let Some(values) = values else {
            return Err(CmpsError::new_err(format!("internal error in cmps (please report it): no particle field {python}")));
        };
        let shape = [self.simulation.particle_count(), self.simulation.dimension()];
        Ok(match values {
            Values::Vector(flat) => PyArray1::from_vec(py, flat).reshape(shape)?.into_any(),
            Values::Scalar(v) => PyArray1::from_vec(py, v).into_any(),
            Values::Code(v) => PyArray1::from_vec(py, v).into_any(),
            Values::Flag(v) => PyArray1::from_vec(py, v).into_any(),
        })
    }
}

/// `directory`/particles.vtkhdf with `directory` created and made absolute (so that two
/// spellings of one directory name the same open file).
fn particle_file_path(py: Python<'_>, directory: &Path) -> PyResult<PathBuf> {
    let io = |source| to_py_err(py, cmps_core::Error::Io { path: directory.display().to_string(), source });
    std::fs::create_dir_all(directory).map_err(io)?;
    Ok(std::fs::canonicalize(directory).map_err(io)?.join(PARTICLE_FILE))
}

/// A diagnostics row as a dict keyed by the diagnostics.csv columns; integer columns as int.
fn diagnostics_dict<'py>(py: Python<'py>, row: &Diagnostics, dimension: usize) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    for (column, value) in Diagnostics::columns(dimension).into_iter().zip(row.values()) {
        if Diagnostics::INTEGER_COLUMNS.contains(&column) {
            dict.set_item(column, value as u64)?;
        } else {
            dict.set_item(column, value)?;
        }
    }
    Ok(dict)
}

/// What one step did: the diagnostics.csv row of the step. Each field of the row is an
/// attribute (integers as int, reals as float, vectors as tuples); `fields()` lists them with
/// what each holds, and `to_dict()` gives the row by columns.
#[pyclass(module = "cmps", name = "StepReport", frozen)]
#[derive(Clone)]
pub struct StepReport {
    row: Diagnostics,
    dimension: usize,
}

#[pymethods]
impl StepReport {
    /// A field of the row, by name (the attributes come from the core's one description of the
    /// row, `Diagnostics::fields`, so they cannot drift from the CSV's columns).
    fn __getattr__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let field = Diagnostics::field(name)
            .ok_or_else(|| PyAttributeError::new_err(format!("'StepReport' object has no attribute '{name}'")))?;
        Ok(match field.value(&self.row) {
            Value::Integer(n) => n.into_pyobject(py)?.into_any(),
            Value::Real(x) => x.into_pyobject(py)?.into_any(),
            Value::Components(c) => PyTuple::new(py, c)?.into_any(),
        })
    }

    fn __dir__(slf: &Bound<'_, Self>) -> PyResult<Vec<String>> {
        let mut names: Vec<String> = slf.get_type().dir()?.extract()?;
        names.extend(Diagnostics::fields().iter().map(|f| f.name.to_string()));
        Ok(names)
    }

    /// The fields of a report, in the order of the columns of diagnostics.csv: a dict from
    /// each attribute's name to what it holds.
    #[staticmethod]
    fn fields(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let dict = PyDict::new(py);
        for field in Diagnostics::fields() {
            dict.set_item(field.name, field.doc)?;
        }
        Ok(dict)
    }

    /// The report as a dict with the columns of diagnostics.csv as keys (as
    /// `Simulation.diagnostics()`).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        diagnostics_dict(py, &self.row, self.dimension)
    }

    fn __repr__(&self) -> String {
        let r = &self.row;
        format!(
            "StepReport(step={}, time={}, dt={}, cg_iterations={}, cg_residual={:e}, max_speed={})",
            r.step, r.time, r.dt, r.cg_iterations, r.cg_residual, r.max_speed
        )
    }
}
