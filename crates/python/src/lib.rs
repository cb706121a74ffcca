//! # digital_sg_adaptive (Python)
//!
//! The Rust core from Python, re-implementing nothing: vehicles and their matrices
//! (`vehicle-dynamics`), the digital speed-gradient controller (`sg-adaptive`, given M only), the
//! exact sampled plant (`ab-sampled`), the paper's case study and the Monte Carlo sweeps
//! (`case-study`). Built by maturin as an abi3 wheel for CPython ≥ 3.9; the typed API is in
//! `digital_sg_adaptive.pyi` beside this crate's `Cargo.toml`.
//!
//! Conventions: every vector is a float64 NumPy array of shape (6,) (a list of six floats is
//! accepted too), every matrix a float64 array of shape (6, 6); η = [x, y, z, φ, θ, ψ] (NED, rad),
//! ν = [u, v, w, p, q, r] (body), τ = [X, Y, Z, K, M, N]. A reference point is a pair
//! `(eta_r, eta_dot_r)`. Errors of the Rust core are raised as [`Error`] subclasses carrying the
//! Rust message; an array of the wrong shape or dtype is a `ValueError` / `TypeError` naming the
//! argument, its shape and its dtype. Long runs release the GIL.

use numpy::{PyArray1, PyArray2, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::exceptions::{PyException, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use sg_adaptive::{Branch, Measurement, ReferencePoint};
use vehicle_dynamics::{Eta, Matrix6, Nu, State, Tau, Vector6, VehicleModel};

pyo3::create_exception!(
    digital_sg_adaptive,
    Error,
    PyException,
    "An error of the Rust core (its message is the Rust error's)."
);
pyo3::create_exception!(
    digital_sg_adaptive,
    VehicleError,
    Error,
    "A vehicle file or preset that cannot be read, or a vehicle that is not physical."
);
pyo3::create_exception!(
    digital_sg_adaptive,
    ConfigError,
    Error,
    "A controller configuration that is malformed or outside the stability conditions (38)–(39)."
);
pyo3::create_exception!(
    digital_sg_adaptive,
    ControlError,
    Error,
    "A controller step that could not be computed (non-finite input, Euler singularity)."
);
pyo3::create_exception!(
    digital_sg_adaptive,
    ScenarioError,
    Error,
    "A scenario file that cannot be read or is invalid, or a plant step that failed."
);
pyo3::create_exception!(
    digital_sg_adaptive,
    MonteCarloError,
    Error,
    "A Monte Carlo sweep refused or failed (spec, options, output folder)."
);

// ---------------------------------------------------------------------------------------------
// Arrays in and out.

/// The dtype and shape of a Python object, for error messages.
fn describe(obj: &Bound<'_, PyAny>) -> String {
    let dtype = obj
        .getattr("dtype")
        .and_then(|d| d.str().map(|s| s.to_string()))
        .ok();
    let shape = obj
        .getattr("shape")
        .and_then(|s| s.str().map(|s| s.to_string()))
        .ok();
    match (dtype, shape) {
        (Some(d), Some(s)) => format!("an array of dtype {d} and shape {s}"),
        _ => format!(
            "a {}",
            obj.get_type()
                .name()
                .map_or_else(|_| "value".to_owned(), |n| n.to_string())
        ),
    }
}

/// The error for a NumPy array that is not what was asked for: a wrong dtype (anything but
/// float64) is a `TypeError`, a float64 array of the wrong shape a `ValueError`, whatever the
/// dtype's kind (float32 and int64 alike are `TypeError`s).
fn array_error(obj: &Bound<'_, PyAny>, message: String) -> PyErr {
    let float64 = obj
        .getattr("dtype")
        .and_then(|d| d.getattr("name"))
        .and_then(|n| n.extract::<String>())
        .is_ok_and(|n| n == "float64");
    if float64 {
        PyValueError::new_err(message)
    } else {
        PyTypeError::new_err(message)
    }
}

/// [`vec6`] with every component finite: the model's functions return NaN matrices for a NaN
/// input, which is never what a caller meant.
fn finite_vec6(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vector6> {
    let v = vec6(name, obj)?;
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "{name}[{i}] must be finite, got {}",
            v[i]
        )));
    }
    Ok(v)
}

/// A vector of six floats: a float64 array of shape (6,) (any strides) or a sequence of six
/// numbers.
fn vec6(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vector6> {
    if let Ok(a) = obj.extract::<PyReadonlyArray1<'_, f64>>() {
        if a.len() != 6 {
            return Err(PyValueError::new_err(format!(
                "{name} must have shape (6,), got {}",
                describe(obj)
            )));
        }
        let view = a.as_array();
        return Ok(Vector6::from_fn(|i, _| view[i]));
    }
    if obj.hasattr("dtype")? {
        // A NumPy array, but not a one-dimensional float64 one.
        return Err(array_error(
            obj,
            format!(
                "{name} must be a float64 array of shape (6,), got {}",
                describe(obj)
            ),
        ));
    }
    match obj.extract::<Vec<f64>>() {
        Ok(v) if v.len() == 6 => Ok(Vector6::from_column_slice(&v)),
        Ok(v) => Err(PyValueError::new_err(format!(
            "{name} must have six components, got {}",
            v.len()
        ))),
        Err(_) => Err(PyTypeError::new_err(format!(
            "{name} must be a float64 array of shape (6,) or six numbers, got {}",
            describe(obj)
        ))),
    }
}

/// A 6×6 matrix: a float64 array of shape (6, 6) or six rows of six numbers.
fn mat6(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Matrix6> {
    if let Ok(a) = obj.extract::<numpy::PyReadonlyArray2<'_, f64>>() {
        if a.shape() != [6, 6] {
            return Err(PyValueError::new_err(format!(
                "{name} must have shape (6, 6), got {}",
                describe(obj)
            )));
        }
        let view = a.as_array();
        return Ok(Matrix6::from_fn(|i, j| view[[i, j]]));
    }
    if obj.hasattr("dtype")? {
        return Err(array_error(
            obj,
            format!(
                "{name} must be a float64 array of shape (6, 6), got {}",
                describe(obj)
            ),
        ));
    }
    let rows: Vec<Vec<f64>> = obj.extract().map_err(|_| {
        PyTypeError::new_err(format!(
            "{name} must be a float64 array of shape (6, 6), got {}",
            describe(obj)
        ))
    })?;
    if rows.len() != 6 || rows.iter().any(|r| r.len() != 6) {
        return Err(PyValueError::new_err(format!(
            "{name} must be six rows of six numbers"
        )));
    }
    Ok(Matrix6::from_fn(|i, j| rows[i][j]))
}

/// A reference point: the pair (eta_r, eta_dot_r).
fn reference(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<ReferencePoint> {
    let (eta, eta_dot): (Bound<'_, PyAny>, Bound<'_, PyAny>) = obj.extract().map_err(|_| {
        PyTypeError::new_err(format!(
            "{name} must be a pair (eta_r, eta_dot_r) of six-vectors, got {}",
            describe(obj)
        ))
    })?;
    Ok(ReferencePoint {
        eta: Eta::from_vector(vec6(&format!("{name}[0] (eta_r)"), &eta)?),
        eta_dot: vec6(&format!("{name}[1] (eta_dot_r)"), &eta_dot)?,
    })
}

fn array6<'py>(py: Python<'py>, v: &Vector6) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v.as_slice())
}

fn array66<'py>(py: Python<'py>, m: &Matrix6) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows: Vec<Vec<f64>> = (0..6)
        .map(|i| (0..6).map(|j| m[(i, j)]).collect())
        .collect();
    Ok(PyArray2::from_vec2(py, &rows)?)
}

fn branch_name(b: Option<Branch>) -> &'static str {
    match b {
        Some(Branch::Optimal) => "optimal",
        Some(Branch::Suboptimal) => "suboptimal",
        Some(Branch::Off) => "off",
        None => "",
    }
}

// ---------------------------------------------------------------------------------------------
// Vehicles.

/// A vehicle: Fossen's 6-DOF model (SNAME), from a shipped preset or a RON file.
#[pyclass(module = "digital_sg_adaptive", frozen)]
#[derive(Debug)]
struct Vehicle {
    inner: vehicle_dynamics::Vehicle,
}

#[pymethods]
impl Vehicle {
    /// A shipped vehicle by its file name, with or without `.ron` (see `Vehicle.presets()`).
    #[staticmethod]
    fn preset(name: &str) -> PyResult<Self> {
        let p = vehicle_dynamics::presets::Preset::from_name(name)
            .map_err(|e| VehicleError::new_err(e.to_string()))?;
        let inner = p
            .try_vehicle()
            .map_err(|e| VehicleError::new_err(e.to_string()))?;
        Ok(Self { inner })
    }

    /// The names of the shipped vehicles.
    #[staticmethod]
    fn presets() -> Vec<&'static str> {
        vehicle_dynamics::presets::Preset::ALL
            .iter()
            .map(|p| p.file_name().trim_end_matches(".ron"))
            .collect()
    }

    /// A vehicle file (RON); errors name the file, line and column, or the field and value.
    #[staticmethod]
    fn from_file(path: std::path::PathBuf) -> PyResult<Self> {
        vehicle_dynamics::Vehicle::from_file(&path)
            .map(|inner| Self { inner })
            .map_err(|e| VehicleError::new_err(e.to_string()))
    }

    /// A vehicle from a dict of its parameters: the fields of a vehicle file (`docs/reference.md`,
    /// *Vehicle files*) with the same names and units, matrices written as in the file's variants
    /// (`{"Diagonal": [...]}`, `{"Full": [[...], ...]}`). Validated as a file is: a mass matrix
    /// that is not positive definite, a negative damping, a thruster layout of rank < 6 raise
    /// VehicleError with the field and the value.
    #[staticmethod]
    fn from_dict(params: &Bound<'_, PyAny>) -> PyResult<Self> {
        let value = dict_json("params", params)?;
        let params: vehicle_dynamics::VehicleParams = serde_json::from_value(value)
            .map_err(|e| VehicleError::new_err(format!("vehicle dict: {e}")))?;
        vehicle_dynamics::Vehicle::from_params(params)
            .map(|inner| Self { inner })
            .map_err(|e| VehicleError::new_err(e.to_string()))
    }

    /// The vehicle's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name().to_owned()
    }

    /// M = M_RB + M_A (6×6).
    fn mass_matrix<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        array66(py, self.inner.mass_matrix())
    }

    /// C(ν) = C_RB(ν) + C_A(ν) (6×6).
    fn coriolis<'py>(
        &self,
        py: Python<'py>,
        nu: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let nu = Nu::from_vector(finite_vec6("nu", nu)?);
        array66(py, &self.inner.coriolis(&nu))
    }

    /// D(|ν|) = D_l + Σ D_qi |νᵢ| (6×6).
    fn damping<'py>(
        &self,
        py: Python<'py>,
        nu: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let nu = Nu::from_vector(finite_vec6("nu", nu)?);
        array66(py, &self.inner.damping(&nu))
    }

    /// g(η), Fossen's sign (left-hand side: M ν̇ + Cν + Dν + g = τ).
    fn restoring<'py>(
        &self,
        py: Python<'py>,
        eta: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let eta = Eta::from_vector(finite_vec6("eta", eta)?);
        Ok(array6(py, &self.inner.restoring(&eta)))
    }

    /// ν̇ = M⁻¹(τ − C(ν)ν − D(|ν|)ν − g(η)) for a body-frame wrench τ (no current).
    fn acceleration<'py>(
        &self,
        py: Python<'py>,
        eta: &Bound<'py, PyAny>,
        nu: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let eta = Eta::from_vector(finite_vec6("eta", eta)?);
        let nu = Nu::from_vector(finite_vec6("nu", nu)?);
        let tau = finite_vec6("tau", tau)?;
        Ok(array6(py, &self.inner.acceleration(&eta, &nu, &tau)))
    }

    fn __repr__(&self) -> String {
        format!("Vehicle({:?})", self.inner.name())
    }
}

/// J(η) (6×6), eq (2): η̇ = J(η)ν. Raises ValueError within reach of θ = ±90°.
#[pyfunction]
fn j_matrix<'py>(py: Python<'py>, eta: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let eta = Eta::from_vector(finite_vec6("eta", eta)?);
    let j = vehicle_dynamics::kinematics::j_matrix(&eta)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    array66(py, &j)
}

// ---------------------------------------------------------------------------------------------
// The controller.

/// A dict argument as a JSON value (through Python's `json` module, so its numbers, strings,
/// lists, dicts and None; NaN or infinity is refused: JSON has none). The value then fills the
/// same Rust type a RON file does: a struct is a dict of its fields, an enum variant a dict of
/// one key (`{"Diagonal": [6.36, 7.12, 18.68, 0.19, 0.14, 0.22]}`, `{"T200": {"volts": 16.0}}`),
/// a unit variant its name as a string, `Some(x)` just `x` and `None` None.
fn dict_json(arg: &str, obj: &Bound<'_, PyAny>) -> PyResult<serde_json::Value> {
    if !obj.is_instance_of::<PyDict>() {
        return Err(PyTypeError::new_err(format!(
            "{arg} must be a dict, got {}",
            describe(obj)
        )));
    }
    let json = obj.py().import("json")?;
    let kwargs = PyDict::new(obj.py());
    kwargs.set_item("allow_nan", false)?;
    let text: String = json
        .call_method("dumps", (obj,), Some(&kwargs))
        .map_err(|e| {
            PyValueError::new_err(format!(
                "{arg}: not a plain dict of numbers, strings, lists and dicts ({e})"
            ))
        })?
        .extract()?;
    serde_json::from_str(&text).map_err(|e| PyValueError::new_err(format!("{arg}: {e}")))
}

/// The digital speed-gradient adaptive controller. It is given the mass matrix M (and its
/// configuration) and nothing else of the vehicle; each `step` takes the measured η, ν and two
/// reference points and returns τ to hold over the next period.
#[pyclass(module = "digital_sg_adaptive")]
#[derive(Debug)]
struct Controller {
    inner: sg_adaptive::Controller,
    last: Option<sg_adaptive::Diagnostics>,
}

fn config_from(
    config: Option<&Bound<'_, PyAny>>,
    preset: Option<&str>,
) -> PyResult<sg_adaptive::ControllerConfig> {
    let named = |name: &str| {
        sg_adaptive::ControllerConfig::preset(name).ok_or_else(|| {
            ConfigError::new_err(format!(
                "no controller preset named `{name}`; the presets are {}",
                sg_adaptive::ControllerConfig::PRESETS.join(", ")
            ))
        })
    };
    let from_value = |value: serde_json::Value| {
        serde_json::from_value::<sg_adaptive::ControllerConfig>(value)
            .map_err(|e| ConfigError::new_err(format!("controller dict: {e}")))
    };
    match (config, preset) {
        (None, None) => Ok(sg_adaptive::ControllerConfig::robust()),
        (None, Some(name)) => named(name),
        // A dict: every field of a controller file, or with a preset the fields that differ
        // from it.
        (Some(c), preset) if c.is_instance_of::<PyDict>() => {
            let fields = dict_json("config", c)?;
            match preset {
                None => from_value(fields),
                Some(name) => {
                    let mut base = serde_json::to_value(named(name)?)
                        .map_err(|e| ConfigError::new_err(e.to_string()))?;
                    if let (Some(b), Some(f)) = (base.as_object_mut(), fields.as_object()) {
                        // No longer the preset itself, unless the dict names it.
                        b.insert("name".into(), serde_json::Value::Null);
                        for (k, v) in f {
                            b.insert(k.clone(), v.clone());
                        }
                    }
                    from_value(base)
                }
            }
        }
        (Some(_), Some(_)) => Err(ConfigError::new_err(
            "give a controller file (config) or a preset name (preset), not both (a dict config \
             may go with a preset: the fields that differ from it)",
        )),
        (Some(c), None) => {
            let path: std::path::PathBuf = c.extract().map_err(|_| {
                PyTypeError::new_err(format!(
                    "config must be a path to a controller file (RON), a dict or None, got {}",
                    describe(c)
                ))
            })?;
            sg_adaptive::ControllerConfig::from_file(&path)
                .map_err(|e| ConfigError::new_err(e.to_string()))
        }
    }
}

#[pymethods]
impl Controller {
    /// A controller for mass matrix `mass` (6×6) with the configuration `config` — a controller
    /// file (RON) or a dict of its fields (`docs/reference.md`, *Controller configurations*) — or
    /// the named `preset` (`Controller.presets()`: "robust", "paper", "case_study"), or a preset
    /// and a dict of the fields that differ from it (`preset="robust", config={"k_p": {"Scalar":
    /// 4.0}}`); neither: the field preset "robust". Gains outside (38)–(39), or a declared delay the linearised loop
    /// cannot fly, raise ConfigError with the numbers that broke them.
    #[new]
    #[pyo3(signature = (mass, config = None, preset = None))]
    fn new(
        mass: &Bound<'_, PyAny>,
        config: Option<&Bound<'_, PyAny>>,
        preset: Option<&str>,
    ) -> PyResult<Self> {
        let mass = mat6("mass", mass)?;
        let config = config_from(config, preset)?;
        let inner = sg_adaptive::Controller::new(&config, &mass)
            .map_err(|e| ConfigError::new_err(e.to_string()))?;
        Ok(Self { inner, last: None })
    }

    /// τ_n for the measured η, ν and the reference at t_n and t_n + h, each a pair
    /// (eta_r, eta_dot_r). The state is unchanged when it raises.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        eta: &Bound<'py, PyAny>,
        nu: &Bound<'py, PyAny>,
        ref_now: &Bound<'py, PyAny>,
        ref_next: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let measurement = Measurement {
            eta: Eta::from_vector(vec6("eta", eta)?),
            nu: Nu::from_vector(vec6("nu", nu)?),
        };
        let now = reference("ref_now", ref_now)?;
        let next = reference("ref_next", ref_next)?;
        let out = self
            .inner
            .step(&measurement, &now, &next)
            .map_err(|e| ControlError::new_err(e.to_string()))?;
        self.last = Some(out.diagnostics);
        Ok(array6(py, out.tau.as_vector()))
    }

    /// The diagnostics of the last step as a dict (None before the first): eta_tilde, v_tilde,
    /// q, delta_q, delta_q_predicted, discriminant, branch, tau1, tau2, tau_norm, saturated,
    /// u_norm, kappa, step_scale, prediction_error, effective_order.
    fn diagnostics<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(d) = &self.last else {
            return Ok(None);
        };
        let out = PyDict::new(py);
        out.set_item("eta_tilde", array6(py, &d.eta_tilde))?;
        out.set_item("v_tilde", array6(py, &d.v_tilde))?;
        out.set_item("q", d.q)?;
        out.set_item("delta_q", d.delta_q)?;
        out.set_item("delta_q_predicted", d.delta_q_predicted)?;
        out.set_item("discriminant", d.discriminant)?;
        out.set_item("discriminant_is_noise", d.discriminant_is_noise)?;
        out.set_item("branch", branch_name(Some(d.branch)))?;
        out.set_item("tau1", array6(py, &d.tau1))?;
        out.set_item("tau2", array6(py, &d.tau2))?;
        out.set_item("tau_norm", d.tau_norm)?;
        out.set_item("saturated", d.saturated)?;
        out.set_item("u_norm", d.u_norm)?;
        out.set_item("kappa", d.kappa)?;
        out.set_item("step_scale", d.step_scale)?;
        out.set_item(
            "prediction_error",
            d.prediction_error.map(|e| array6(py, &e)),
        )?;
        out.set_item("effective_order", d.effective_order)?;
        Ok(Some(out))
    }

    /// The sampling period h (s).
    #[getter]
    fn period(&self) -> f64 {
        self.inner.period()
    }

    /// The declared delay + measurement age L (s): `step` expects the reference at t_n + L and
    /// t_n + L + h.
    #[getter]
    fn lead(&self) -> f64 {
        self.inner.lead()
    }

    /// The configuration's name (a preset's), or None for one written by hand.
    #[getter]
    fn config_name(&self) -> Option<String> {
        self.inner.config().name.clone()
    }

    /// The names of the controller presets.
    #[staticmethod]
    fn presets() -> Vec<&'static str> {
        sg_adaptive::ControllerConfig::PRESETS.to_vec()
    }

    /// A preset's configuration as a dict (the fields of a controller file): a start for a
    /// configuration of your own, which `Controller(M, config=d)` takes back.
    #[staticmethod]
    fn preset_config(py: Python<'_>, name: &str) -> PyResult<Py<PyAny>> {
        let config = config_from(None, Some(name))?;
        let text =
            serde_json::to_string(&config).map_err(|e| ConfigError::new_err(e.to_string()))?;
        Ok(py.import("json")?.call_method1("loads", (text,))?.unbind())
    }

    /// The linearised closed loop's margins (None for s ≠ 1): declared (s), delay_margin (s; None:
    /// beyond the scan), gain_margin_up, gain_margin_down, and per_dof (a list of six dicts with
    /// k_p, k_v, kappa, radius_at_declared, delay_margin, gain_margin_up, gain_margin_down).
    fn margins<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(m) = self.inner.margins() else {
            return Ok(None);
        };
        let out = PyDict::new(py);
        out.set_item("declared", m.declared)?;
        out.set_item("delay_margin", m.delay_margin)?;
        out.set_item("gain_margin_up", m.gain_margin_up)?;
        out.set_item("gain_margin_down", m.gain_margin_down)?;
        let per_dof = PyList::empty(py);
        for d in &m.per_dof {
            let x = PyDict::new(py);
            x.set_item("k_p", d.law.k_p)?;
            x.set_item("k_v", d.law.k_v)?;
            x.set_item("kappa", d.law.kappa)?;
            x.set_item("radius_at_declared", d.radius_at_declared)?;
            x.set_item("delay_margin", d.delay_margin)?;
            x.set_item("gain_margin_up", d.gain_margin_up)?;
            x.set_item("gain_margin_down", d.gain_margin_down)?;
            per_dof.append(x)?;
        }
        out.set_item("per_dof", per_dof)?;
        Ok(Some(out))
    }
}

// ---------------------------------------------------------------------------------------------
// Scenarios, the plant, runs.

/// A scenario: a vehicle (the plant), the controller's M and configuration, a reference path.
#[pyclass(module = "digital_sg_adaptive", frozen)]
#[derive(Debug)]
struct Scenario {
    inner: closed_loop::Scenario,
}

fn setup_error(e: impl std::fmt::Display) -> PyErr {
    ScenarioError::new_err(e.to_string())
}

/// The records of a run as a dict of 1-D arrays (pandas-ready): the columns of the case study's
/// samples.csv.
fn records_dict<'py>(
    py: Python<'py>,
    run: &closed_loop::RunResult,
) -> PyResult<Bound<'py, PyDict>> {
    let r = &run.records;
    let out = PyDict::new(py);
    let column = |f: &dyn Fn(&closed_loop::Record) -> f64| -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, r.iter().map(f).collect())
    };
    out.set_item("t", column(&|x| x.t))?;
    let eta = ["x", "y", "z", "phi", "theta", "psi"];
    let nu = ["u", "v", "w", "p", "q", "r"];
    let tau = ["X", "Y", "Z", "K", "M", "N"];
    // The columns of samples.csv, in its order.
    type Field = fn(&closed_loop::Record) -> [f64; 6];
    let groups: [(&str, &[&str; 6], Field); 5] = [
        ("", &eta, |x| x.eta),
        ("ref_", &eta, |x| x.eta_r),
        ("", &nu, |x| x.nu),
        ("ref_", &nu, |x| x.nu_r),
        ("tau_", &tau, |x| x.tau),
    ];
    for (prefix, names, field) in groups {
        for (i, name) in names.iter().enumerate() {
            out.set_item(format!("{prefix}{name}"), column(&|x| field(x)[i]))?;
        }
    }
    out.set_item("Q", column(&|x| x.q))?;
    out.set_item("eta_err", column(&|x| x.eta_err))?;
    out.set_item("v_err", column(&|x| x.v_err))?;
    // A NumPy array of str, like every other column (the docs say arrays).
    let branches: Vec<&str> = r.iter().map(|x| branch_name(x.branch)).collect();
    let numpy = py.import("numpy")?;
    out.set_item(
        "branch",
        numpy.call_method1("array", (PyList::new(py, branches)?,))?,
    )?;
    let outcome = outcome_name(&run.outcome);
    let (t, cause) = run.outcome.early().unzip();
    out.set_item("outcome", outcome)?;
    out.set_item("diverged_at", t)?;
    out.set_item("cause", cause)?;
    Ok(out)
}

/// How a run ended, as the records' `outcome` says it.
fn outcome_name(stop: &closed_loop::Stop) -> &'static str {
    match stop {
        closed_loop::Stop::Completed => "completed",
        closed_loop::Stop::Interrupted { .. } => "interrupted",
        closed_loop::Stop::Failed { cause, .. } if cause.is_divergence() => "diverged",
        closed_loop::Stop::Failed { .. } => "failed",
    }
}

/// A scenario's closed loop, stepped from Python: the same loop `Scenario.run` flies (the
/// scenario's own controller, knowing only M), one period per `step()`.
#[pyclass(module = "digital_sg_adaptive")]
struct ClosedLoop {
    inner: closed_loop::ClosedLoop<
        vehicle_dynamics::Vehicle,
        closed_loop::SgLaw,
        closed_loop::Reference,
    >,
}

#[pymethods]
impl ClosedLoop {
    /// Flies one sampling period and returns its record — a dict of `t`, `eta`, `eta_r`, `nu`,
    /// `nu_r`, `tau` (arrays of 6), `eta_err`, `v_err`, `Q` and `branch` — or None once the run
    /// has ended (`stopped` says how).
    fn step<'py>(&mut self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Ok(period) = self.inner.step() else {
            return Ok(None);
        };
        let r = period.record;
        let out = PyDict::new(py);
        out.set_item("t", r.t)?;
        for (name, v) in [
            ("eta", r.eta),
            ("eta_r", r.eta_r),
            ("nu", r.nu),
            ("nu_r", r.nu_r),
            ("tau", r.tau),
        ] {
            out.set_item(name, PyArray1::from_slice(py, &v))?;
        }
        out.set_item("eta_err", r.eta_err)?;
        out.set_item("v_err", r.v_err)?;
        out.set_item("Q", r.q)?;
        out.set_item("branch", branch_name(r.branch))?;
        Ok(Some(out))
    }

    /// None while the run flies; then how it ended: a dict of `outcome` ("completed",
    /// "interrupted", "diverged" or "failed"), `t` and `cause` (None for a completed run).
    #[getter]
    fn stopped<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(stop) = self.inner.stopped() else {
            return Ok(None);
        };
        let out = PyDict::new(py);
        let (t, cause) = stop.early().unzip();
        out.set_item("outcome", outcome_name(stop))?;
        out.set_item("t", t)?;
        out.set_item("cause", cause)?;
        Ok(Some(out))
    }

    /// How many periods a complete run flies.
    #[getter]
    fn steps(&self) -> usize {
        self.inner.steps()
    }

    /// Periods flown so far.
    #[getter]
    fn periods_flown(&self) -> usize {
        self.inner.periods_flown()
    }

    fn __repr__(&self) -> String {
        format!(
            "ClosedLoop(periods_flown={}, steps={})",
            self.inner.periods_flown(),
            self.inner.steps()
        )
    }
}

#[pymethods]
impl Scenario {
    /// The scenario's closed loop, to step period by period (`ClosedLoop.step()`): the same
    /// loop as `run`, bit for bit.
    fn closed_loop(&self) -> PyResult<ClosedLoop> {
        let options = closed_loop::RunOptions::default();
        let law = self
            .inner
            .law(options)
            .map_err(|e| ConfigError::new_err(e.to_string()))?;
        let inner = self
            .inner
            .owned_closed_loop(law, options)
            .map_err(setup_error)?;
        Ok(ClosedLoop { inner })
    }

    /// The paper's §7 case study, embedded (the BlueROV2 Heavy on the sea-bottom manoeuvre).
    #[staticmethod]
    fn paper() -> PyResult<Self> {
        closed_loop::Scenario::paper()
            .map(|inner| Self { inner })
            .map_err(setup_error)
    }

    /// A scenario file (RON); relative vehicle paths are taken from its folder.
    #[staticmethod]
    fn from_file(path: std::path::PathBuf) -> PyResult<Self> {
        closed_loop::Scenario::from_file(&path)
            .map(|inner| Self { inner })
            .map_err(setup_error)
    }

    /// The sampling period h (s).
    #[getter]
    fn period(&self) -> f64 {
        self.inner.spec().controller.period
    }

    /// The path's duration (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.reference().duration()
    }

    /// The plant's vehicle (which the controller is not given).
    fn vehicle(&self) -> Vehicle {
        Vehicle {
            inner: self.inner.vehicle().clone(),
        }
    }

    /// The M the scenario gives the controller (6×6).
    fn controller_mass<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        array66(py, self.inner.controller_mass())
    }

    /// A fresh controller with the scenario's configuration and M.
    fn controller(&self) -> PyResult<Controller> {
        let inner = sg_adaptive::Controller::new(
            &self.inner.spec().controller,
            self.inner.controller_mass(),
        )
        .map_err(|e| ConfigError::new_err(e.to_string()))?;
        Ok(Controller { inner, last: None })
    }

    /// The reference point (eta_r, eta_dot_r) at time t (finite; before 0 it is the start, after
    /// the path's end its final pose).
    fn reference<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyTuple>> {
        if !t.is_finite() {
            return Err(PyValueError::new_err(format!("t must be finite, got {t}")));
        }
        let r = self.inner.reference().at(t);
        PyTuple::new(py, [array6(py, r.eta.as_vector()), array6(py, &r.eta_dot)])
    }

    /// The initial state (eta, nu): the path's start plus the scenario's offset.
    fn initial_state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let r0 = self.inner.reference().at(0.0);
        let eta = r0.eta.as_vector() + Vector6::from(self.inner.spec().initial_offset);
        let nu = Vector6::from(self.inner.spec().initial_velocity);
        PyTuple::new(py, [array6(py, &eta), array6(py, &nu)])
    }

    /// The scenario's plant, stepped period by period with the case study's exact sampler.
    fn plant(&self) -> Plant {
        Plant {
            vehicle: self.inner.vehicle().clone(),
            current: self
                .inner
                .spec()
                .current
                .map_or_else(Vector6::zeros, Vector6::from),
            earth_current: self.inner.spec().earth_current.map_or_else(
                vehicle_dynamics::Vector3::zeros,
                vehicle_dynamics::Vector3::from,
            ),
            sampler: ab_sampled::ExactSampler {
                method: self.inner.spec().plant,
            },
            warm: ab_sampled::SamplerWarm::with_damping_kinks(),
        }
    }

    /// Runs the scenario's closed loop (the GIL is released) and returns its records as a dict
    /// of 1-D arrays (the columns of samples.csv) plus `outcome`, `diverged_at`, `cause`.
    fn run<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let scenario = &self.inner;
        let run = py
            .detach(|| closed_loop::run_scenario(scenario, closed_loop::RunOptions::default()))
            .map_err(|e| ConfigError::new_err(e.to_string()))?;
        records_dict(py, &run)
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(vehicle={:?}, h={}, duration={})",
            self.inner.vehicle().name(),
            self.inner.spec().controller.period,
            self.inner.reference().duration()
        )
    }
}

/// A scenario's plant: the vehicle with its currents, integrated exactly over each period with
/// τ held (DOP853, the case study's sampler, warm from period to period).
#[pyclass(module = "digital_sg_adaptive")]
#[derive(Debug)]
struct Plant {
    vehicle: vehicle_dynamics::Vehicle,
    current: Vector6,
    earth_current: vehicle_dynamics::Vector3,
    sampler: ab_sampled::ExactSampler,
    warm: ab_sampled::SamplerWarm,
}

#[pymethods]
impl Plant {
    /// The state (eta, nu) at t + h from (eta, nu) at t with τ held over [t, t + h).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        eta: &Bound<'py, PyAny>,
        nu: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        t: f64,
        h: f64,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let x = State::new(
            Eta::from_vector(vec6("eta", eta)?),
            Nu::from_vector(vec6("nu", nu)?),
        );
        let tau = Tau::from_vector(vec6("tau", tau)?);
        let plant = vehicle_dynamics::Plant::with_disturbances(
            &self.vehicle,
            vehicle_dynamics::Zero,
            vehicle_dynamics::Constant(self.current),
        )
        .with_earth_current(self.earth_current);
        let next = self
            .sampler
            .advance_warm(&plant, t, &x, &tau, h, &mut self.warm)
            .map_err(|e| ScenarioError::new_err(format!("plant: {e}")))?;
        PyTuple::new(
            py,
            [
                array6(py, next.eta.as_vector()),
                array6(py, next.nu.as_vector()),
            ],
        )
    }
}

/// Runs a scenario file, or the embedded paper case study when `path` is None, and returns its
/// records as a dict of arrays (see `Scenario.run`).
#[pyfunction]
#[pyo3(signature = (path = None))]
fn run_scenario<'py>(
    py: Python<'py>,
    path: Option<std::path::PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let s = match path {
        None => Scenario::paper()?,
        Some(p) => Scenario::from_file(p)?,
    };
    s.run(py)
}

// ---------------------------------------------------------------------------------------------
// Monte Carlo.

/// The per-run rows of a sweep's runs.csv as columns: numbers as float arrays (empty cells NaN),
/// the rest as lists of str.
fn csv_columns<'py>(py: Python<'py>, path: &std::path::Path) -> PyResult<Bound<'py, PyDict>> {
    let mut reader = csv::Reader::from_path(path)
        .map_err(|e| MonteCarloError::new_err(format!("{}: {e}", path.display())))?;
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| MonteCarloError::new_err(format!("{}: {e}", path.display())))?
        .iter()
        .map(str::to_owned)
        .collect();
    let mut cells: Vec<Vec<String>> = vec![Vec::new(); header.len()];
    for row in reader.records() {
        let row = row.map_err(|e| MonteCarloError::new_err(format!("{}: {e}", path.display())))?;
        for (k, v) in row.iter().enumerate().take(header.len()) {
            cells[k].push(v.to_owned());
        }
    }
    let out = PyDict::new(py);
    for (name, values) in header.iter().zip(cells) {
        let numbers: Option<Vec<f64>> = values
            .iter()
            .map(|v| {
                if v.is_empty() {
                    Some(f64::NAN)
                } else {
                    v.parse().ok()
                }
            })
            .collect();
        match numbers {
            Some(n) if values.iter().any(|v| !v.is_empty()) => {
                out.set_item(name, PyArray1::from_vec(py, n))?
            }
            _ => out.set_item(name, PyList::new(py, values)?)?,
        }
    }
    Ok(out)
}

/// Runs a Monte Carlo sweep into the folder `out` (resumable: the same call continues an
/// interrupted sweep) and returns {"summary": dict, "runs": dict of columns, "seconds": float}.
/// `spec` is a sweep spec file (RON) or None for the default sweep; `runs` and `seed` override
/// the spec's; `threads` = 0 uses every core. `progress(done, total)` is called after every chunk
/// of runs (e.g. `tqdm`: `lambda done, total: bar.update(done - bar.n)`). The GIL is released
/// while runs are computed. Bit-identical for any thread count.
#[pyfunction]
#[pyo3(signature = (out, spec = None, runs = None, seed = None, threads = 0, progress = None))]
fn montecarlo<'py>(
    py: Python<'py>,
    out: std::path::PathBuf,
    spec: Option<std::path::PathBuf>,
    runs: Option<usize>,
    seed: Option<u64>,
    threads: usize,
    progress: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    use monte_carlo::{SweepOptions, SweepSpec};
    // Every argument is checked before anything is written: a progress that is not callable
    // would otherwise fail at the first chunk, with the sweep's files already on disk.
    if let Some(p) = &progress
        && !p.is_callable()
    {
        return Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "montecarlo: `progress` must be callable as progress(done, total), got {}",
            describe(p)
        )));
    }
    let mc_error = |e: monte_carlo::MonteCarloError| MonteCarloError::new_err(e.to_string());
    let (sweep_spec, dir) = match &spec {
        None => (SweepSpec::paper(), None),
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| {
                MonteCarloError::new_err(format!("cannot read the sweep spec {}: {e}", p.display()))
            })?;
            (
                SweepSpec::from_ron_str(&text, &p.display().to_string()).map_err(mc_error)?,
                p.parent().map(std::path::Path::to_path_buf),
            )
        }
    };
    let runs = runs.unwrap_or(sweep_spec.runs);
    let seed = seed.unwrap_or(sweep_spec.seed);
    let options = SweepOptions {
        threads,
        ..SweepOptions::new(out.clone())
    };
    let started = std::time::Instant::now();
    // The progress callback is told after each chunk, from the sweep's own observer (the GIL
    // taken for the call only); an exception in it stops the sweep and is raised here.
    let mut observer = Progress {
        callback: progress.map(Bound::unbind),
        error: None,
    };
    let report = py
        .detach(|| {
            monte_carlo::sweep_observed(
                &sweep_spec,
                seed,
                runs,
                dir.as_deref(),
                &options,
                &mut observer,
            )
        })
        .map_err(mc_error)?;
    if let Some(e) = observer.error {
        return Err(e);
    }
    if !report.complete {
        return Err(MonteCarloError::new_err(format!(
            "the sweep in {} stopped at {} of {runs} runs",
            out.display(),
            report.runs_done + report.runs_resumed
        )));
    }
    let result = PyDict::new(py);
    let summary = std::fs::read_to_string(out.join("summary.json")).map_err(|e| {
        MonteCarloError::new_err(format!("{}: {e}", out.join("summary.json").display()))
    })?;
    let json = py.import("json")?;
    result.set_item("summary", json.call_method1("loads", (summary,))?)?;
    result.set_item("runs", csv_columns(py, &out.join("runs.csv"))?)?;
    result.set_item("seconds", started.elapsed().as_secs_f64())?;
    Ok(result)
}

/// The Python progress callback as a sweep observer.
struct Progress {
    callback: Option<Py<PyAny>>,
    error: Option<PyErr>,
}

impl monte_carlo::SweepObserver for Progress {
    fn chunk_done(&mut self, done: usize, total: usize) -> std::ops::ControlFlow<()> {
        let Some(cb) = &self.callback else {
            return std::ops::ControlFlow::Continue(());
        };
        match Python::attach(|py| cb.call1(py, (done, total)).map(drop)) {
            Ok(()) => std::ops::ControlFlow::Continue(()),
            Err(e) => {
                self.error = Some(e);
                std::ops::ControlFlow::Break(())
            }
        }
    }
}

/// digital_sg_adaptive — the digital speed-gradient adaptive controller (Jordán & Bustamante) for
/// vehicles with uncertain dynamics, Fossen's 6-DOF vehicle models and the paper's case study,
/// from Python. Nothing is re-implemented here: every call runs the Rust crates.
///
/// Vehicle: a shipped preset (`Vehicle.presets()`) or a vehicle file; M, C(ν), D(ν), g(η), ν̇.
/// Controller: given M only (and a preset or a controller file); `step` gives τ.
/// Scenario / run_scenario: a closed-loop run as NumPy arrays. Plant: the exact sampled plant.
/// montecarlo: a parameter-uncertainty sweep. j_matrix: J(η).
/// Errors are `Error` subclasses carrying the Rust messages.
#[pymodule]
fn digital_sg_adaptive(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("Error", py.get_type::<Error>())?;
    m.add("VehicleError", py.get_type::<VehicleError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("ControlError", py.get_type::<ControlError>())?;
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("MonteCarloError", py.get_type::<MonteCarloError>())?;
    m.add_class::<Vehicle>()?;
    m.add_class::<Controller>()?;
    m.add_class::<Scenario>()?;
    m.add_class::<Plant>()?;
    m.add_class::<ClosedLoop>()?;
    m.add_function(wrap_pyfunction!(j_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(run_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(montecarlo, m)?)?;
    Ok(())
}
