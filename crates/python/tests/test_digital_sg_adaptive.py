"""The Python package against the Rust core: the same numbers bit for bit, the same error messages,
clear refusals of wrong arrays, the GIL released during long runs.

The Rust executables (`case-study`, `montecarlo`) are the independent side of the comparisons:
they are found in $DSA_BIN_DIR (CI sets it), in $CARGO_TARGET_DIR/release, or in the workspace's
target/release. A missing
executable fails the test; nothing here skips.
"""

import csv
import os
import pathlib
import subprocess
import threading
import time

import numpy as np
import pytest

import digital_sg_adaptive as dsa

ROOT = pathlib.Path(__file__).resolve().parents[3]


def executable(name):
    # $DSA_BIN_DIR, else the release folder of $CARGO_TARGET_DIR, else the workspace's target/.
    default = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release"
    folder = pathlib.Path(os.environ.get("DSA_BIN_DIR", default))
    path = folder / name
    assert path.is_file(), (
        f"the Rust executable {path} is missing: build it with "
        f"`cargo build --release -p case-study --bin {name}` (or set DSA_BIN_DIR)"
    )
    return str(path)


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return rows


@pytest.fixture(scope="module")
def paper_records():
    return dsa.run_scenario()


# --- the paper case, bit for bit ------------------------------------------------------------


def test_the_paper_case_equals_the_rust_binarys_samples_bit_for_bit(tmp_path, paper_records):
    out = tmp_path / "cs"
    subprocess.run(
        [executable("case-study"), "--no-studies", "--no-figures", "--out", str(out)],
        check=True,
        capture_output=True,
    )
    rows = read_csv(out / "samples.csv")
    assert len(rows) == len(paper_records["t"]) == 2050
    numeric = [k for k in rows[0] if k != "branch"]
    for name in numeric:
        # The CSV writes the shortest round-trip decimal of every f64: parsing it back is exact.
        rust = np.array([float(r[name]) for r in rows])
        assert np.array_equal(rust, paper_records[name]), name
    assert [r["branch"] for r in rows] == paper_records["branch"].tolist()
    assert paper_records["outcome"] == "completed" and paper_records["cause"] is None


def test_a_python_loop_of_controller_and_plant_reproduces_the_rust_closed_loop(paper_records):
    s = dsa.Scenario.paper()
    controller, plant, h = s.controller(), s.plant(), s.period
    eta, nu = s.initial_state()
    n = len(paper_records["t"])
    etas, taus = np.empty((n, 6)), np.empty((n, 6))
    for k in range(n):
        t = k * h
        tau = controller.step(eta, nu, s.reference(t), s.reference(t + h))
        etas[k], taus[k] = eta, tau
        eta, nu = plant.step(eta, nu, tau, t, h)
    names = ["x", "y", "z", "phi", "theta", "psi"]
    for i, name in enumerate(names):
        assert np.array_equal(etas[:, i], paper_records[name]), name
    for i, name in enumerate(["X", "Y", "Z", "K", "M", "N"]):
        assert np.array_equal(taus[:, i], paper_records["tau_" + name]), name
    d = controller.diagnostics()
    assert d["branch"] in ("optimal", "suboptimal") and d["eta_tilde"].shape == (6,)
    # The paper's claim holds from Python too: a residual of order 1e-4 after the transient.
    assert np.median(paper_records["eta_err"][100:]) < 1e-3


# --- the model, against textbook properties ---------------------------------------------------


def test_the_vehicle_matrices_have_their_physical_properties():
    v = dsa.Vehicle.preset("bluerov2_heavy_vonbenzon2022")
    assert v.name == "BlueROV2 Heavy (von Benzon et al. 2022)"
    assert set(dsa.Vehicle.presets()) == {
        "bluerov2_heavy_vonbenzon2022",
        "bluerov2_heavy_wu2018",
        "rexrov_berg2012",
    }
    m = v.mass_matrix()
    assert m.shape == (6, 6) and m.dtype == np.float64
    assert np.allclose(m, m.T) and np.all(np.linalg.eigvalsh(m) > 0)
    rng = np.random.default_rng(1)
    for _ in range(20):
        nu = rng.normal(size=6)
        c = v.coriolis(nu)
        assert abs(nu @ c @ nu) < 1e-9 * (1 + np.abs(c).max())  # C(nu) does no work
        d = v.damping(nu)
        assert np.all(np.linalg.eigvalsh(0.5 * (d + d.T)) >= -1e-12)  # D dissipates
    # At rest (C = D = 0 at nu = 0) the acceleration is M^-1 of the restoring force alone,
    # and level, g has no moment: only the excess weight, downwards (+z in NED).
    g = v.restoring(np.zeros(6))
    accel = v.acceleration(np.zeros(6), np.zeros(6), np.zeros(6))
    assert np.allclose(v.mass_matrix() @ accel, -g, rtol=0, atol=1e-12)
    assert np.allclose(g[[0, 1]], 0) and g[2] != 0
    # J(eta): its linear block is a rotation.
    j = dsa.j_matrix([0.0, 0.0, 0.0, 0.3, -0.2, 1.1])
    r = j[:3, :3]
    assert np.allclose(r @ r.T, np.eye(3), atol=1e-14) and abs(np.linalg.det(r) - 1) < 1e-14


# --- errors ------------------------------------------------------------------------------------


def rust_error_of(args):
    """The message the Rust executable prints for a refused input (its stderr, sans `error: `)."""
    p = subprocess.run(args, capture_output=True, text=True)
    assert p.returncode == 2, p
    line = p.stderr.strip().splitlines()[-1]
    return line.split("error: ", 1)[-1]


def test_errors_are_exceptions_with_the_rust_messages(tmp_path):
    bad = tmp_path / "bad.ron"
    bad.write_text("(controller: (order: 1,, ))\n")
    with pytest.raises(dsa.ScenarioError) as e:
        dsa.Scenario.from_file(bad)
    rust = rust_error_of([executable("case-study"), "--scenario", str(bad), "--out", str(tmp_path / "o")])
    assert str(e.value) in rust and "bad.ron:1:" in str(e.value), (str(e.value), rust)
    assert isinstance(e.value, dsa.Error)

    with pytest.raises(dsa.VehicleError, match="no vehicle preset named `bluerov3`"):
        dsa.Vehicle.preset("bluerov3")
    vehicle = tmp_path / "v.ron"
    vehicle.write_text('(name: "x",)')
    with pytest.raises(dsa.VehicleError, match="v.ron"):
        dsa.Vehicle.from_file(vehicle)

    # Not positive definite: refused with the number.
    with pytest.raises(dsa.ConfigError, match="M"):
        dsa.Controller(-np.eye(6))
    # A NaN measurement: refused, the state unchanged.
    c = dsa.Controller(dsa.Vehicle.preset("bluerov2_heavy_wu2018").mass_matrix())
    hold = (np.zeros(6), np.zeros(6))
    with pytest.raises(dsa.ControlError):
        c.step([np.nan, 0, 0, 0, 0, 0], np.zeros(6), hold, hold)
    assert c.diagnostics() is None
    tau = c.step(np.array([0.1, 0, 0, 0, 0, 0.0]), np.zeros(6), hold, hold)
    assert tau.shape == (6,) and tau[0] < 0  # pushes back towards the reference


def test_missing_files_and_invalid_numbers_are_refused_with_what_and_where(tmp_path):
    missing = str(tmp_path / "nope.ron")
    for call, kind in [
        (lambda: dsa.Vehicle.from_file(missing), dsa.VehicleError),
        (lambda: dsa.Scenario.from_file(missing), dsa.ScenarioError),
        (lambda: dsa.Controller(np.eye(6), config=missing), dsa.ConfigError),
        (lambda: dsa.montecarlo(tmp_path / "out", spec=missing), dsa.MonteCarloError),
    ]:
        with pytest.raises(kind, match="nope.ron: No such file"):
            call()
    assert not (tmp_path / "out").exists()  # nothing written for a refused sweep
    s = dsa.Scenario.paper()
    plant, (eta, nu) = s.plant(), s.initial_state()
    for h in (0.0, -0.1, float("nan")):
        with pytest.raises(dsa.ScenarioError, match="must be finite and > 0"):
            plant.step(eta, nu, np.zeros(6), 0.0, h)
    with pytest.raises(ValueError, match="t must be finite"):
        s.reference(float("nan"))
    with pytest.raises(OverflowError):
        dsa.montecarlo(tmp_path / "neg", runs=10, threads=-1)
    # A progress that cannot be called is refused before anything is written (it once wrote
    # .lock, checkpoint.json, manifest.json and runs.csv, then raised "'int' object is not
    # callable").
    with pytest.raises(TypeError, match="`progress` must be callable"):
        dsa.montecarlo(tmp_path / "progress", runs=2, progress=5)
    assert not (tmp_path / "progress").exists()


def test_arrays_of_the_wrong_shape_or_dtype_are_refused_clearly():
    c = dsa.Controller(np.diag([20.0, 21.0, 32.0, 0.45, 0.37, 0.59]))
    hold = (np.zeros(6), np.zeros(6))
    with pytest.raises(ValueError, match=r"eta must have shape \(6,\), got an array of dtype float64 and shape \(5,\)"):
        c.step(np.zeros(5), np.zeros(6), hold, hold)
    with pytest.raises(TypeError, match=r"nu must be a float64 array of shape \(6,\), got an array of dtype int64"):
        c.step(np.zeros(6), np.zeros(6, dtype=np.int64), hold, hold)
    with pytest.raises(ValueError, match=r"nu must be a float64 array of shape \(6,\), got an array of dtype float64 and shape \(2, 3\)"):
        c.step(np.zeros(6), np.zeros((2, 3)), hold, hold)
    with pytest.raises(TypeError, match=r"ref_now must be a pair \(eta_r, eta_dot_r\)"):
        c.step(np.zeros(6), np.zeros(6), np.zeros(12), hold)
    with pytest.raises(ValueError, match=r"mass must have shape \(6, 6\)"):
        dsa.Controller(np.eye(5))
    with pytest.raises(ValueError, match="six components, got 3"):
        dsa.j_matrix([0.0, 0.0, 0.0])
    # Lists and non-contiguous float64 views are fine.
    assert c.step(list(np.zeros(6)), np.zeros(12)[::2], hold, hold).shape == (6,)
    # A wrong dtype is a TypeError whatever its kind (float32 as int64); a wrong shape of
    # float64 a ValueError.
    with pytest.raises(TypeError, match=r"dtype float32"):
        c.step(np.zeros(6), np.zeros(6, dtype=np.float32), hold, hold)
    with pytest.raises(TypeError, match=r"mass must be a float64 array of shape \(6, 6\), got an array of dtype float32"):
        dsa.Controller(np.eye(6, dtype=np.float32))
    with pytest.raises(ValueError, match=r"mass must be a float64 array of shape \(6, 6\), got an array of dtype float64 and shape \(36,\)"):
        dsa.Controller(np.zeros(36))


def test_the_model_refuses_non_finite_inputs_instead_of_returning_nan():
    v = dsa.Vehicle.preset("bluerov2_heavy")
    nan = [0.0, float("nan"), 0.0, 0.0, 0.0, 0.0]
    for call in (
        lambda: v.coriolis(nan),
        lambda: v.damping(nan),
        lambda: v.restoring(nan),
        lambda: v.acceleration(np.zeros(6), nan, np.zeros(6)),
        lambda: v.acceleration(np.zeros(6), np.zeros(6), [0, 0, 0, 0, 0, float("inf")]),
        lambda: dsa.j_matrix(nan),
    ):
        with pytest.raises(ValueError, match=r"\[\d\] must be finite, got (nan|NaN|inf)"):
            call()
    # Finite inputs still work.
    assert np.isfinite(v.coriolis(np.ones(6))).all()


def test_short_preset_names_docs_and_array_columns():
    # The Rust constructors' names: bluerov2_heavy is the von Benzon 2022 set, rexrov Berg 2012.
    short = dsa.Vehicle.preset("bluerov2_heavy")
    full = dsa.Vehicle.preset("bluerov2_heavy_vonbenzon2022")
    assert short.name == full.name
    assert np.array_equal(short.mass_matrix(), full.mass_matrix())
    assert dsa.Vehicle.preset("rexrov").name == dsa.Vehicle.preset("rexrov_berg2012").name
    with pytest.raises(dsa.VehicleError, match="bluerov2_heavy"):
        dsa.Vehicle.preset("bluerov3")
    # help(dsa) says what the module is.
    assert "speed-gradient" in dsa.__doc__ and "Controller" in dsa.__doc__
    # Every column of a run is a NumPy array, the branch names included.
    r = dsa.run_scenario()
    assert isinstance(r["branch"], np.ndarray) and r["branch"].shape == r["t"].shape
    assert set(r["branch"].tolist()) <= {"optimal", "suboptimal", "off", ""}


# --- long runs -----------------------------------------------------------------------------------


def test_a_run_releases_the_gil():
    ticks = []
    stop = threading.Event()

    def ticker():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    s = dsa.Scenario.paper()
    t = threading.Thread(target=ticker)
    t.start()
    windows = []
    for _ in range(10):
        start = time.perf_counter()
        s.run()
        windows.append((start, time.perf_counter()))
    stop.set()
    t.join()
    during = [x for x in ticks if any(a < x < b for a, b in windows)]
    busy = sum(b - a for a, b in windows)
    # With the GIL held the ticker could not run inside a call at all; released, it ticks about
    # once a millisecond (a third of that is plenty on a loaded machine).
    assert len(during) >= max(5, busy / 0.003), f"{len(during)} ticks in {busy:.3f} s of runs"


def test_a_sweep_from_python_is_the_rust_sweep_and_reports_progress(tmp_path):
    calls = []
    one = dsa.montecarlo(tmp_path / "py1", runs=12, seed=3, threads=1, progress=lambda d, n: calls.append((d, n)))
    two = dsa.montecarlo(tmp_path / "py2", runs=12, seed=3, threads=2)
    assert calls and calls[-1] == (12, 12) and all(a[0] <= b[0] for a, b in zip(calls, calls[1:]))
    assert one["summary"]["runs"] == 12
    rust = tmp_path / "rust"
    subprocess.run(
        [executable("montecarlo"), "--runs", "12", "--seed", "3", "--threads", "2", "--out", str(rust)],
        check=True,
        capture_output=True,
    )
    rust_rows = (rust / "runs.csv").read_bytes()
    assert (tmp_path / "py1" / "runs.csv").read_bytes() == rust_rows
    assert (tmp_path / "py2" / "runs.csv").read_bytes() == rust_rows
    for name, column in one["runs"].items():
        other = two["runs"][name]
        if isinstance(column, np.ndarray):
            assert np.array_equal(column, other, equal_nan=True), name
        else:
            assert column == other, name
    assert list(one["runs"]["outcome"]) == ["converged"] * 12
    with pytest.raises(dsa.MonteCarloError, match="runs"):
        dsa.montecarlo(tmp_path / "bad", runs=0)


def test_the_type_stubs_describe_the_module():
    """Every public name of the module is in digital_sg_adaptive.pyi with the same methods, and
    the stubs name nothing the module lacks."""
    import ast

    stub = ast.parse((ROOT / "crates" / "python" / "digital_sg_adaptive.pyi").read_text())
    aliases = {"Vec6", "Mat6", "RefPoint", "StrPath"}
    top = {}
    for node in stub.body:
        if isinstance(node, (ast.ClassDef, ast.FunctionDef)):
            top[node.name] = node
        elif isinstance(node, (ast.AnnAssign, ast.Assign)):
            target = node.target if isinstance(node, ast.AnnAssign) else node.targets[0]
            top[target.id] = node
    # (maturin's package re-exports the extension module, also named digital_sg_adaptive)
    public = {n for n in dir(dsa) if not n.startswith("_")} - {"digital_sg_adaptive"}
    public |= {"__version__"}
    assert public == set(top) - aliases
    for name, node in top.items():
        if isinstance(node, ast.ClassDef) and not issubclass(getattr(dsa, name), Exception):
            stubbed = {f.name for f in node.body if isinstance(f, ast.FunctionDef)} - {"__init__"}
            actual = {m for m in dir(getattr(dsa, name)) if not m.startswith("_")}
            assert stubbed == actual, name


def test_presets_margins_and_the_declared_delay():
    m = dsa.Vehicle.preset("bluerov2_heavy_wu2018").mass_matrix()
    assert set(dsa.Controller.presets()) == {"paper", "robust", "case_study"}
    robust = dsa.Controller(m)
    assert robust.config_name == "robust" and abs(robust.lead - 0.06) < 1e-15
    paper = dsa.Controller(m, preset="paper")
    assert paper.config_name == "paper" and paper.lead == 0.0
    mr, mp = robust.margins(), paper.margins()
    # The field preset is rated above its declared delay; the paper's law at ~20 ms.
    assert mr["delay_margin"] > 0.12 > mr["declared"] and len(mr["per_dof"]) == 6
    assert mp["delay_margin"] < 0.03
    with pytest.raises(dsa.ConfigError, match="no controller preset named `fast`"):
        dsa.Controller(m, preset="fast")
    with pytest.raises(dsa.ConfigError, match="not both"):
        dsa.Controller(m, config="x.ron", preset="paper")


def test_the_installed_extension_is_stripped():
    # Built with the workspace's release profile (line tables kept for Rust backtraces) the
    # extension is 40 MB; stripped (pyproject's `strip = true`) under 10 MB.
    ext = pathlib.Path(dsa.__file__).parent
    (so,) = [p for p in ext.iterdir() if p.suffix in (".so", ".pyd")]
    assert so.stat().st_size < 10_000_000, f"{so}: {so.stat().st_size} bytes: debug information kept?"
    # No DWARF section left: the ELF section headers name none (.debug_*).
    data = so.read_bytes()
    if data[:4] == b"\x7fELF" and data[4] == 2:  # 64-bit ELF (Linux)
        import struct

        shoff = struct.unpack_from("<Q", data, 0x28)[0]
        shentsize, shnum, shstrndx = struct.unpack_from("<HHH", data, 0x3A)
        strtab_off = struct.unpack_from("<Q", data, shoff + shstrndx * shentsize + 0x18)[0]
        names = []
        for i in range(shnum):
            name_off = struct.unpack_from("<I", data, shoff + i * shentsize)[0]
            end = data.index(b"\0", strtab_off + name_off)
            names.append(data[strtab_off + name_off : end].decode())
        assert ".text" in names, names
        assert not [n for n in names if n.startswith(".debug")], names


def test_a_vehicle_and_a_controller_configuration_from_dicts(tmp_path):
    # The vehicle: a dict with the fields of a vehicle file gives the same vehicle as the file.
    ron = """(
    name: "dict check",
    source: "test",
    mass: 20.0,
    inertia_cg: Diagonal((0.4, 0.5, 0.6)),
    r_g: (0.0, 0.0, 0.0),
    added_mass: Diagonal((8.0, 12.0, 20.0, 0.2, 0.2, 0.3)),
    linear_damping: Diagonal((15.0, 20.0, 30.0, 1.0, 1.0, 1.0)),
    quadratic_damping: Diagonal((120.0, 180.0, 200.0, 1.5, 1.5, 1.5)),
    weight: 196.0,
    buoyancy: 198.0,
    r_b: (0.0, 0.0, -0.02),
)"""
    path = tmp_path / "v.ron"
    path.write_text(ron)
    params = {
        "name": "dict check",
        "source": "test",
        "mass": 20.0,
        "inertia_cg": {"Diagonal": [0.4, 0.5, 0.6]},
        "r_g": [0.0, 0.0, 0.0],
        "added_mass": {"Diagonal": [8.0, 12.0, 20.0, 0.2, 0.2, 0.3]},
        "linear_damping": {"Diagonal": [15.0, 20.0, 30.0, 1.0, 1.0, 1.0]},
        "quadratic_damping": {"Diagonal": [120.0, 180.0, 200.0, 1.5, 1.5, 1.5]},
        "weight": 196.0,
        "buoyancy": 198.0,
        "r_b": [0.0, 0.0, -0.02],
    }
    a, b = dsa.Vehicle.from_file(path), dsa.Vehicle.from_dict(params)
    nu = np.array([0.3, -0.1, 0.2, 0.05, -0.02, 0.1])
    assert np.array_equal(a.mass_matrix(), b.mass_matrix())
    assert np.array_equal(a.damping(nu), b.damping(nu))
    assert b.mass_matrix()[0, 0] == 28.0  # m + X_u̇
    # Validated as a file is: a negative damping names the field.
    bad = dict(params, linear_damping={"Diagonal": [15.0, 20.0, -30.0, 1.0, 1.0, 1.0]})
    with pytest.raises(dsa.VehicleError, match="linear_damping"):
        dsa.Vehicle.from_dict(bad)
    with pytest.raises(dsa.VehicleError, match="missing field `mass`"):
        dsa.Vehicle.from_dict({k: v for k, v in params.items() if k != "mass"})
    with pytest.raises(ValueError, match="params"):
        dsa.Vehicle.from_dict(dict(params, mass=float("nan")))
    with pytest.raises(TypeError, match="params must be a dict"):
        dsa.Vehicle.from_dict([1, 2])

    # The controller: a preset's dict comes back as the same controller (same τ, bit for bit).
    m = b.mass_matrix()
    ref = (np.array([1.0, 0.0, 5.0, 0.0, 0.0, 0.2]), np.zeros(6))
    eta, nu0 = np.array([0.8, 0.1, 5.2, 0.0, 0.0, 0.0]), np.zeros(6)
    for name in dsa.Controller.presets():
        d = dsa.Controller.preset_config(name)
        assert isinstance(d, dict) and d["name"] == name
        x, y = dsa.Controller(m, preset=name), dsa.Controller(m, config=d)
        assert np.array_equal(x.step(eta, nu0, ref, ref), y.step(eta, nu0, ref, ref))
        assert y.config_name == name
    # A preset with the fields that differ: no longer the preset, and the gain takes effect.
    c = dsa.Controller(m, preset="robust", config={"k_p": {"Scalar": 4.0}})
    assert c.config_name is None
    base = dsa.Controller(m, preset="robust")
    assert not np.array_equal(c.step(eta, nu0, ref, ref), base.step(eta, nu0, ref, ref))
    # Refused with the reason: an unknown field, a gain outside (38)-(39), NaN.
    with pytest.raises(dsa.ConfigError, match="unknown field `k_q`"):
        dsa.Controller(m, preset="robust", config={"k_q": {"Scalar": 4.0}})
    with pytest.raises(dsa.ConfigError):
        dsa.Controller(m, preset="paper", config={"k_v": {"Scalar": 1000.0}})
    with pytest.raises(ValueError, match="config"):
        dsa.Controller(m, preset="robust", config={"k_p": {"Scalar": float("inf")}})
    with pytest.raises(dsa.ConfigError, match="no controller preset named"):
        dsa.Controller(m, preset="fast", config={})


def test_a_closed_loop_stepped_from_python_is_the_run_bit_for_bit():
    s = dsa.Scenario.paper()
    whole = s.run()
    loop = s.closed_loop()
    assert loop.stopped is None and loop.steps == len(whole["t"])
    records = []
    while (r := loop.step()) is not None:
        records.append(r)
    assert loop.stopped == {"outcome": "completed", "t": None, "cause": None}
    assert loop.step() is None and loop.periods_flown == loop.steps  # ended stays ended
    assert len(records) == len(whole["t"])
    t = np.array([r["t"] for r in records])
    assert np.array_equal(t, whole["t"])
    for i, name in enumerate(["x", "y", "z", "phi", "theta", "psi"]):
        assert np.array_equal(np.array([r["eta"][i] for r in records]), whole[name]), name
    for i, name in enumerate(["X", "Y", "Z", "K", "M", "N"]):
        assert np.array_equal(np.array([r["tau"][i] for r in records]), whole["tau_" + name]), name
    assert np.array_equal(np.array([r["eta_err"] for r in records]), whole["eta_err"])
    assert [r["branch"] for r in records] == list(whole["branch"])
