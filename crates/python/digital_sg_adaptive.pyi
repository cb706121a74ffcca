"""Digital speed-gradient adaptive path tracking (Jordán & Bustamante), Fossen's 6-DOF vehicle
model, the paper's case study and Monte Carlo sweeps: the Rust core from Python.

Vectors are float64 arrays of shape (6,) (a list of six floats is accepted), matrices float64
arrays of shape (6, 6). eta = [x, y, z, phi, theta, psi] (NED, rad), nu = [u, v, w, p, q, r]
(body), tau = [X, Y, Z, K, M, N]. A reference point is a pair (eta_r, eta_dot_r).
"""

from os import PathLike
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

Vec6 = Union[npt.NDArray[np.float64], Sequence[float]]
Mat6 = Union[npt.NDArray[np.float64], Sequence[Sequence[float]]]
RefPoint = Tuple[Vec6, Vec6]
StrPath = Union[str, "PathLike[str]"]

class Error(Exception):
    """An error of the Rust core; its message is the Rust error's."""

class VehicleError(Error):
    """A vehicle file or preset that cannot be read, or a vehicle that is not physical."""

class ConfigError(Error):
    """A controller configuration that is malformed or outside the conditions (38)-(39)."""

class ControlError(Error):
    """A controller step that could not be computed (non-finite input, Euler singularity)."""

class ScenarioError(Error):
    """A scenario that cannot be read or is invalid, or a plant step that failed."""

class MonteCarloError(Error):
    """A Monte Carlo sweep refused or failed (spec, options, output folder)."""

class Vehicle:
    """Fossen's 6-DOF model of a vehicle (SNAME), from a shipped preset or a RON file."""

    @staticmethod
    def preset(name: str) -> "Vehicle":
        """A shipped vehicle by file name, with or without `.ron` (see `Vehicle.presets()`)."""
    @staticmethod
    def presets() -> List[str]:
        """The names of the shipped vehicles."""
    @staticmethod
    def from_file(path: StrPath) -> "Vehicle":
        """A vehicle file (RON); errors name the file, line and column, or field and value."""
    @staticmethod
    def from_dict(params: Dict[str, Any]) -> "Vehicle":
        """A vehicle from a dict of the vehicle file's fields (matrices as {"Diagonal": [...]}
        etc.), validated as a file is: VehicleError with the field and the value."""
    @property
    def name(self) -> str: ...
    def mass_matrix(self) -> npt.NDArray[np.float64]:
        """M = M_RB + M_A, shape (6, 6)."""
    def coriolis(self, nu: Vec6) -> npt.NDArray[np.float64]:
        """C(nu) = C_RB(nu) + C_A(nu), shape (6, 6)."""
    def damping(self, nu: Vec6) -> npt.NDArray[np.float64]:
        """D(|nu|) = D_l + sum_i D_qi |nu_i|, shape (6, 6)."""
    def restoring(self, eta: Vec6) -> npt.NDArray[np.float64]:
        """g(eta) in Fossen's sign (M nu' + C nu + D nu + g = tau), shape (6,)."""
    def acceleration(self, eta: Vec6, nu: Vec6, tau: Vec6) -> npt.NDArray[np.float64]:
        """nu' = M^-1 (tau - C(nu) nu - D(|nu|) nu - g(eta)), shape (6,)."""

def j_matrix(eta: Vec6) -> npt.NDArray[np.float64]:
    """J(eta), shape (6, 6): eta' = J(eta) nu (eq 2). ValueError near theta = +-90 deg."""

class Controller:
    """The digital speed-gradient adaptive controller: it is given M and its gains only."""

    def __init__(self, mass: Mat6, config: Optional[Union[StrPath, Dict[str, Any]]] = None, preset: Optional[str] = None) -> None:
        """`config`: a controller file (RON) or a dict of its fields, or `preset`: a preset's name
        (`Controller.presets()`), or a preset with a dict of the fields that differ from it;
        neither: the field preset "robust"."""
    @staticmethod
    def presets() -> List[str]:
        """The controller presets' names: "paper", "robust", "case_study"."""
    @staticmethod
    def preset_config(name: str) -> Dict[str, Any]:
        """A preset's configuration as a dict of the controller file's fields."""
    @property
    def lead(self) -> float:
        """The declared delay + measurement age (s): `step` wants the reference at t_n + lead
        and t_n + lead + h."""
    @property
    def config_name(self) -> Optional[str]:
        """The preset's name, or None for a configuration written by hand."""
    def margins(self) -> Optional[Dict[str, Any]]:
        """The linearised closed loop's delay and gain margins (None for s != 1)."""
    def step(self, eta: Vec6, nu: Vec6, ref_now: RefPoint, ref_next: RefPoint) -> npt.NDArray[np.float64]:
        """tau_n to hold over [t_n, t_n + h) for the measured eta, nu and the reference at
        t_n + lead and t_n + lead + h. The controller's state is unchanged when it raises."""
    def diagnostics(self) -> Optional[Dict[str, Any]]:
        """The last step's diagnostics (eta_tilde, v_tilde, q, branch, tau1, tau2, ...)."""
    @property
    def period(self) -> float:
        """The sampling period h (s)."""

class Plant:
    """A scenario's plant, integrated exactly over each period with tau held."""

    def step(self, eta: Vec6, nu: Vec6, tau: Vec6, t: float, h: float) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(eta, nu) at t + h from (eta, nu) at t, tau held over [t, t + h)."""

class Scenario:
    """A plant, the controller's M and gains, and a reference path."""

    @staticmethod
    def paper() -> "Scenario":
        """The paper's section-7 case study (embedded)."""
    @staticmethod
    def from_file(path: StrPath) -> "Scenario": ...
    @property
    def period(self) -> float: ...
    @property
    def duration(self) -> float: ...
    def vehicle(self) -> Vehicle:
        """The plant's vehicle (which the controller is not given)."""
    def controller_mass(self) -> npt.NDArray[np.float64]:
        """The M the scenario gives the controller."""
    def controller(self) -> Controller:
        """A fresh controller with the scenario's gains and M."""
    def reference(self, t: float) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(eta_r, eta_dot_r) at time t."""
    def initial_state(self) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(eta, nu) at t = 0."""
    def plant(self) -> Plant:
        """The scenario's plant (a fresh one, warm-started from its first period)."""
    def run(self) -> Dict[str, Any]:
        """The closed loop; the columns of samples.csv as 1-D arrays, plus `outcome`
        ("completed", "interrupted", "diverged" or "failed"), `diverged_at`, `cause`. Releases
        the GIL."""
    def closed_loop(self) -> "ClosedLoop":
        """The same closed loop as `run`, to step period by period (bit for bit)."""

class ClosedLoop:
    """A scenario's closed loop, one sampling period per `step()`."""

    def step(self) -> Optional[Dict[str, Any]]:
        """Flies one period: its record (`t`, `eta`, `eta_r`, `nu`, `nu_r`, `tau` as arrays of 6,
        `eta_err`, `v_err`, `Q`, `branch`), or None once the run has ended."""
    @property
    def stopped(self) -> Optional[Dict[str, Any]]:
        """None while flying; then {"outcome", "t", "cause"}."""
    @property
    def steps(self) -> int:
        """Periods of a complete run."""
    @property
    def periods_flown(self) -> int: ...

def run_scenario(path: Optional[StrPath] = None) -> Dict[str, Any]:
    """Runs a scenario file, or the paper case when `path` is None (see `Scenario.run`)."""

def montecarlo(
    out: StrPath,
    spec: Optional[StrPath] = None,
    runs: Optional[int] = None,
    seed: Optional[int] = None,
    threads: int = 0,
    progress: Optional[Callable[[int, int], Any]] = None,
) -> Dict[str, Any]:
    """A Monte Carlo sweep into the folder `out` (resumable); returns {"summary": dict,
    "runs": dict of columns, "seconds": float}. `progress(done, total)` after every chunk.
    Releases the GIL; every core by default; bit-identical for any thread count."""
