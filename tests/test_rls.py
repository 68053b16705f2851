"""Online identification: rls_step converges to the true theta on noise-free data from the regressor;
its generated C equals CasADi; in float its covariance stays symmetric positive definite over 10^5
updates; ``[controller] adapt = true`` runs bit for bit the same in the C harness and in Python,
identifies the drive friction in the closed loop, and is refused without runtime entries."""
import ctypes
import subprocess
import sys

import numpy as np
import pytest

from codegen.description.reader import setup_from_dict
from codegen.description.schema import ArmFileError
from codegen.export.catalog import rls_export
from codegen.export.render import render, write
from codegen.model.adapt import adapted, state_size
from codegen.model.regressor import identifiable_entries, regressor
from codegen.model.rls import covariance, initial_ud, rls_step, ud_size
from codegen.simulation.closed_loop import RUNS, LoopFunctions, log_columns, simulate
from codegen.simulation.compare import first_difference
from codegen.simulation.harness import prepare_loop

from arms import default_dict, to_toml
from cbuild import call_flat, casadi_outputs, compile_shared
from tools import require_tools

pytestmark = pytest.mark.filterwarnings("ignore:.*triangle inequality")

CONVERGED_TOL = 1e-6        # relative error of every identifiable entry after the synthetic run
SYNTHETIC_STEPS = 600
SYNTHETIC_FORGETTING = 0.99   # the prior's weight decays as lambda^k: 0.99^600 = 2e-3
FLOAT_STEPS = 100_000       # float32 updates in the health test
FLOAT_CHECK_EVERY = 1000
CLOSED_LOOP_TOL = 0.05      # relative error of the identified k_v before the friction step
ZERO = np.zeros(3)
SEED = 2121            # each test draws from a generator of its own, seeded with this

# entries the default arm's regressor separates on random states (its full column rank set)
IDENTIFIABLE = ["drive", "link[1].fluid.cd_transverse", "link[2].fluid.cd_transverse", "link[1].fluid.added_mass",
                "link[2].fluid.added_mass"]


def adapt_dict(runtime=IDENTIFIABLE, **controller) -> dict:
    d = default_dict()
    d["parameters"] = {"runtime": list(runtime)}
    d["controller"] = {**d.get("controller", {}), "adapt": True, **controller}
    return d


@pytest.fixture(scope="module")
def setup():
    return setup_from_dict(adapt_dict(), "puma3.toml")


def random_state(rng, n):
    return rng.uniform(-2, 2, n), rng.uniform(-1.5, 1.5, n), rng.uniform(-3, 3, n)


def test_rls_converges_to_the_true_theta_on_noise_free_data():
    rng = np.random.default_rng(SEED)
    setup = setup_from_dict(adapt_dict(adapt_forgetting=SYNTHETIC_FORGETTING), "puma3.toml")
    arm = setup.arm
    entries = identifiable_entries(arm)
    m = len(entries)
    f, reg = rls_step(arm, setup.controller), regressor(arm)
    truth = np.array([e.nominal for e in entries]) * rng.uniform(0.6, 1.8, m)
    theta, ud = np.array([e.nominal for e in entries]), np.array(initial_ud(m))
    rows = []
    for _ in range(SYNTHETIC_STEPS):
        q, qd, qdd = random_state(rng, arm.n)
        y, tau0 = (np.array(v) for v in reg(q, qd, qdd, ZERO, ZERO, ZERO, ZERO))
        rows.append(y)
        theta, ud, _ = (np.array(v).ravel() for v in f(q, qd, qdd, tau0.ravel() + y @ truth, theta, ud))
    assert np.linalg.matrix_rank(np.vstack(rows)) == m, "the synthetic data does not excite every entry"
    rel = np.abs(theta / truth - 1.0)
    worst = int(np.argmax(rel))
    assert rel[worst] <= CONVERGED_TOL, f"{entries[worst].name}: relative error {rel[worst]:.2e} > {CONVERGED_TOL:g}"
    assert np.linalg.eigvalsh(covariance(ud, m)).min() > 0


def test_rls_bounded_estimate_is_the_projection_onto_nonnegative_coefficients(setup):
    """A torque that pulls every coefficient negative: the least-squares estimate goes below 0, the
    bounded one is max(theta, 0), never below."""
    rng = np.random.default_rng(SEED)
    arm = setup.arm
    entries = identifiable_entries(arm)
    m = len(entries)
    f, reg = rls_step(arm, setup.controller), regressor(arm)
    theta, ud = np.array([e.nominal for e in entries]), np.array(initial_ud(m))
    for _ in range(50):
        q, qd, qdd = random_state(rng, arm.n)
        y, tau0 = (np.array(v) for v in reg(q, qd, qdd, ZERO, ZERO, ZERO, ZERO))
        tau = tau0.ravel() - y @ np.array([e.nominal for e in entries])
        theta, ud, used = (np.array(v).ravel() for v in f(q, qd, qdd, tau, theta, ud))
        assert np.array_equal(used, np.maximum(theta, 0.0))
    assert theta.min() < 0.0, "the data never pulled an estimate below 0"


@pytest.fixture(scope="module")
def built(setup, tmp_path_factory):
    require_tools("gcc")
    out = {}
    for precision in ("double", "float"):
        folder = tmp_path_factory.mktemp(precision)
        export = rls_export(setup.arm, setup.controller)
        write(render(setup, [export], precision), folder)
        out[precision] = (export.function, ctypes.CDLL(str(compile_shared(folder, folder / "librls.so"))))
    return out


def test_generated_rls_step_equals_casadi_bit_for_bit(setup, built):
    rng = np.random.default_rng(SEED)
    f, dll = built["double"]
    m = f.numel_in(4)
    for k in range(50):
        q, qd, qdd = random_state(rng, setup.arm.n)
        args = [q, qd, qdd, rng.uniform(-50, 50, 3), rng.uniform(0, 2, m),
                np.concatenate([rng.uniform(1e-3, 2, m), rng.uniform(-1, 1, ud_size(m) - m)])]
        for j, (want, got) in enumerate(zip(casadi_outputs(f, args), call_flat(dll, f, args))):
            assert np.array_equal(want, got), (f"{f.name_out(j)}, state {k}: "
                                               f"|C - CasADi| = {np.abs(want - got).max():.3e}")


def test_float_covariance_stays_positive_definite_over_1e5_updates(setup, built):
    """float32 C, 10^5 updates on a slow two-tone motion (some directions barely excited), torque
    noise 0.05 N m: D > 0, U D U^T Cholesky-factorable and its smallest eigenvalue > 0 at every check."""
    f, dll = built["float"]
    arm = setup.arm
    entries = identifiable_entries(arm)
    m = len(entries)
    reg = regressor(arm)
    truth = np.array([e.nominal for e in entries]) * 1.3
    theta, ud = np.array([e.nominal for e in entries]), np.array(initial_ud(m))
    noise = np.random.default_rng(7)
    ts = 1e-3
    phase = np.array([0.0, 1.0, 2.0])
    for k in range(FLOAT_STEPS):
        t = k * ts
        q = 0.8 * np.sin(0.7 * t + phase) + 0.3 * np.sin(3.1 * t)
        qd = 0.56 * np.cos(0.7 * t + phase) + 0.93 * np.cos(3.1 * t)
        qdd = -0.392 * np.sin(0.7 * t + phase) - 2.883 * np.sin(3.1 * t)
        if k % 10 == 0:       # the regressor in double is the slow part: refresh it every 10 updates
            y, tau0 = (np.array(v) for v in reg(q, qd, qdd, ZERO, ZERO, ZERO, ZERO))
        tau = tau0.ravel() + y @ truth + 0.05 * noise.standard_normal(arm.n)
        theta, ud, _ = call_flat(dll, f, [q, qd, qdd, tau, theta, ud], "float")
        if k % FLOAT_CHECK_EVERY == 0 or k == FLOAT_STEPS - 1:
            assert np.all(np.isfinite(theta)) and np.all(np.isfinite(ud)), f"update {k}: not finite"
            assert ud[:m].min() > 0, f"update {k}: D has {ud[:m].min():.3e}"
            p = covariance(ud, m)
            assert np.array_equal(p, p.T)
            np.linalg.cholesky(p)                     # raises if P is not positive definite
            assert np.linalg.eigvalsh(p).min() > 0, f"update {k}: min eigenvalue {np.linalg.eigvalsh(p).min():.3e}"


def test_adapt_is_refused_without_runtime_entries(tmp_path):
    d = adapt_dict(runtime=[])
    with pytest.raises(ArmFileError, match=r"controller\.adapt"):
        setup_from_dict(d, "puma3.toml")
    with pytest.raises(ArmFileError, match="load_from = 'table'"):
        setup_from_dict(adapt_dict(load_from="table"), "puma3.toml")
    path = tmp_path / "arm.toml"
    path.write_text(to_toml(d))
    proc = subprocess.run([sys.executable, "-m", "codegen", "generate", str(path), "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert "controller.adapt" in proc.stderr and "runtime" in proc.stderr, proc.stderr
    assert not (tmp_path / "out").exists()


def test_adapt_state_layout():
    s = setup_from_dict(adapt_dict(runtime=["drive"]), "puma3.toml")
    n, m = s.arm.n, len(adapted(s.arm, s.controller))
    assert m == 2 * n
    assert state_size(s.arm, s.controller) == 3 * n + 2 + 2 * m + ud_size(m) + 4 * n + n * m
    f = LoopFunctions.of(s).controller
    assert f.nnz_in(f.index_in("state")) == state_size(s.arm, s.controller)


def drive_only(every=1):
    d = adapt_dict(runtime=["drive"], adapt_every=every)
    d["scenario"] = {**d.get("scenario", {}), "plant_fluid_scale": 1.0}   # the only mismatch: the friction step
    return setup_from_dict(d, "puma3.toml")


def test_adapt_identifies_the_friction_in_the_closed_loop():
    """Drive entries adapted, the plant's fluid as the model's: every k_v within 5 % of the truth
    just before the friction step; after it (x 1.2 at 2 s) joints 1 and 2's k_v within 5 % of the
    new value by 2.4 s (joint 0's k_v and M_fr trade off: its speed barely varies after the step)."""
    s = drive_only()
    from codegen.simulation.trajectory import reference
    ref = reference(s)
    n, m = s.arm.n, 2 * s.arm.n
    at = {int(np.searchsorted(ref.t, 1.99)): (1.0, [0, 1, 2]),
          int(np.searchsorted(ref.t, 2.4)): (s.scenario.friction_step_scale, [1, 2])}
    seen = {}

    def record(k, _inputs, outputs):
        if k in at:
            seen[k] = outputs[1][3 * n + 2 + m:3 * n + 2 + 2 * m].copy()
    simulate(s, ref, RUNS[3], recorder=record)
    for k, (scale, joints) in at.items():
        k_v = seen[k][0::2][joints]
        truth = scale * np.array([s.arm.links[j].drive.k_v for j in joints])
        rel = np.abs(k_v / truth - 1.0)
        assert rel.max() <= CLOSED_LOOP_TOL, f"t = {ref.t[k]:.2f} s: k_v {k_v} vs {truth}: {rel.max():.1%}"


@pytest.fixture(scope="module")
def adapt_loop(tmp_path_factory):
    require_tools("cmake", "gcc")
    s = drive_only(every=10)
    return s, prepare_loop(s, tmp_path_factory.mktemp("adapt"))


@pytest.mark.parametrize("run", [RUNS[0], RUNS[3]], ids=lambda r: r.name)
def test_adapt_loop_c_equals_python(adapt_loop, run):
    s, loop = adapt_loop
    c_log = loop.run_c(run, f"{run.name}_adapt")
    py_log = simulate(s, loop.ref, run)
    diff = first_difference(c_log, py_log, log_columns(s.arm.n), 0.0)
    assert diff is None, f"{run.name}: C and Python differ with adapt: {diff}"


def test_adapt_changes_the_run():
    """The estimate is used: the adaptive controller's voltages differ from the plain one's."""
    s = drive_only()
    plain = setup_from_dict({**default_dict(), "parameters": {"runtime": ["drive"]},
                             "scenario": {**default_dict().get("scenario", {}), "plant_fluid_scale": 1.0}},
                            "puma3.toml")
    from codegen.simulation.trajectory import reference
    ref = reference(s)
    a, b = simulate(s, ref, RUNS[3]), simulate(plain, ref, RUNS[3])
    u = slice(1 + 3 * s.arm.n, 1 + 4 * s.arm.n)
    assert not np.array_equal(a[:, u], b[:, u])
