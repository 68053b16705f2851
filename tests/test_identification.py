"""Identification (python -m codegen identify / excite): against a plant whose true coefficients the
test draws and identification never sees; the linear algebra on synthetic regressors with known
rank defects; the written description read back; bad inputs refused with exit 2, nothing written."""
from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tomllib
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from codegen.commands.cli import main
from codegen.description.load import default_setup, load_setup
from codegen.description.parameters import entries as arm_entries
from codegen.identification.excite import bounds, excite, trajectory_text
from codegen.identification.fit import fit
from codegen.identification.identify import identify
from codegen.identification.logs import read_log, write_recorded
from codegen.identification.write import check_written, identified_text
from codegen.model.regressor import identifiable_entries
from codegen.simulation.closed_loop import log_columns
from codegen.simulation.derived import check_limits
from codegen.simulation.harness_io import write_log
from codegen.simulation.recorded import recorded_run, true_plant
from codegen.simulation.trajectory import load_trajectory
from tests.tools import REPO

pytestmark = pytest.mark.filterwarnings("ignore:.*triangle inequality")

GOAL = 0.05               # identifiable coefficients within 5 % of the truth (issue 21)
HELD_OUT_R2 = 0.999       # torque R^2 on the held-out window, rows where the motor moves
EXCITATION_S = 6.0        # s, shorter than the published 8 s run to keep the test under a minute
MAX_CONDITION = 100.0     # of the optimised excitation's scaled regressor
SEED = 5
# two OpenBLAS kernels every x86-64 with AVX2 runs (numpy's wheels carry a DYNAMIC_ARCH OpenBLAS that
# OPENBLAS_CORETYPE forces), and how far the excitations they give may differ: the largest coefficient
# difference over the largest coefficient (measured 2.4e-4 Haswell vs SkylakeX, 7.8e-5 vs Sandybridge;
# another local optimum differs by the coefficients' own size)
KERNELS = ("Haswell", "Sandybridge")
KERNEL_SPREAD = 1e-2


def recorded_excitation(folder: Path, setup):
    """An excitation of the arm, a plant at seeded true factors, its sensor log (CSV) in ``folder``:
    (excitation, trajectory file, log file, truth, (t, q, x2, current))."""
    ex = excite(setup, EXCITATION_S, seed=SEED)
    trajectory = folder / "excitation.toml"
    trajectory.write_text(trajectory_text(setup, ex))
    plant_setup, plant_p, truth = true_plant(setup, SEED)
    ref = load_trajectory(trajectory, plant_setup)
    t, q, x2, current = recorded_run(plant_setup, ref, plant_p)
    log = folder / "recorded.csv"
    write_recorded(log, setup.arm, t, q, current, x2)
    return ex, trajectory, log, truth, (t, q, x2, current)


@pytest.fixture(scope="module")
def puma_run(tmp_path_factory):
    """The built-in arm: an excitation, a plant at seeded true factors, its sensor log (CSV)."""
    setup = default_setup()
    return setup, *recorded_excitation(tmp_path_factory.mktemp("ident"), setup)


def identified_in(folder: str) -> dict:
    """The built-in arm's excitation coefficients and the entries identified on its log (for a
    subprocess under a forced BLAS kernel)."""
    setup = default_setup()
    ex, _, log, _, _ = recorded_excitation(Path(folder), setup)
    ident = identify(setup, read_log(log, setup.arm))
    return {"coefficients": np.concatenate([ex.a.ravel(), ex.b.ravel()]).tolist(),
            "identified": sorted(e.name for e in ident.fit.entries if e.identifiable)}


def test_the_same_entries_are_identified_under_two_openblas_kernels(tmp_path):
    """The excitation's optimiser once landed on another local optimum under another BLAS kernel
    (4 entries identified instead of 8): its design (excite.py) must not hang on the last bits."""
    if platform.machine() != "x86_64":
        pytest.skip(f"OPENBLAS_CORETYPE {', '.join(KERNELS)}: x86-64 kernels, this is {platform.machine()}")
    runs = {}
    for kernel in KERNELS:
        folder = tmp_path / kernel
        folder.mkdir()
        env = {**os.environ, "OPENBLAS_CORETYPE": kernel, "OPENBLAS_VERBOSE": "2"}
        code = f"import json, sys; from tests.test_identification import identified_in; " \
               f"print(json.dumps(identified_in({str(folder)!r})))"
        done = subprocess.run([sys.executable, "-W", "ignore", "-c", code], cwd=REPO, env=env, capture_output=True,
                              text=True, timeout=600)
        assert done.returncode == 0, done.stderr[-2000:]
        if f"Core: {kernel}" not in done.stdout + done.stderr:
            pytest.skip(f"numpy's BLAS did not take OPENBLAS_CORETYPE={kernel} (not a DYNAMIC_ARCH OpenBLAS)")
        runs[kernel] = json.loads(done.stdout.strip().splitlines()[-1])
    first, second = (runs[k] for k in KERNELS)
    assert first["identified"] == second["identified"], \
        f"identified under {KERNELS[0]}: {first['identified']}; under {KERNELS[1]}: {second['identified']}"
    a, b = np.array(first["coefficients"]), np.array(second["coefficients"])
    spread = np.abs(a - b).max() / np.abs(a).max()
    assert spread <= KERNEL_SPREAD, f"the excitations differ by {spread:.3g} of the largest coefficient " \
                                    f"(> {KERNEL_SPREAD:g}) under {' and '.join(KERNELS)}"


def test_identifiable_coefficients_are_within_the_goal(puma_run):
    setup, _, _, log, truth, _ = puma_run
    ident = identify(setup, read_log(log, setup.arm))
    known = [e for e in ident.fit.entries if e.identifiable]
    assert len(known) >= 6, f"only {len(known)} identifiable entries: {[e.name for e in known]}"
    errors = {e.name: e.estimate / truth[e.name] - 1 for e in known}
    bad = {k: f"{100 * v:+.2f} %" for k, v in errors.items() if abs(v) > GOAL}
    assert not bad, f"identifiable coefficients off the truth by more than {100 * GOAL:g} %: {bad}"
    for e in ident.fit.entries:                  # the combinations too
        if e.combination:
            true_c = truth[e.name] + sum(a * truth[n] for n, a in e.combination_terms)
            assert abs(e.combination_value / true_c - 1) <= GOAL, f"{e.combination} = {e.combination_value} vs {true_c}"
    assert ident.on_holdout["r2"] >= HELD_OUT_R2, f"held-out R^2 {ident.on_holdout['r2']:.6f} < {HELD_OUT_R2}"


def test_unidentifiable_entries_are_named_not_estimated(puma_run):
    """The waist column rotates about its own axis: its drag and added mass have no effect; its spin
    drag and the waist's viscous friction are one column (both proportional to qd0)."""
    setup, _, _, log, _, _ = puma_run
    entries = {e.name: e for e in identify(setup, read_log(log, setup.arm)).fit.entries}
    for field in ("cd_transverse", "added_mass_scale"):
        e = entries[f"link[0].fluid.{field}"]
        assert not e.identifiable and "no effect" in e.reason and e.estimate == e.nominal, e
    spin, k_v = entries["link[0].fluid.k_spin"], entries["drive[0].k_v"]
    assert not spin.identifiable and "collinear" in spin.reason and "drive[0].k_v" in spin.reason, spin
    assert not k_v.identifiable and k_v.combination.startswith("drive[0].k_v +") and "k_spin" in k_v.combination


def test_tanh_friction_biases_coulomb_unless_slow_rows_are_left_out(puma_run):
    """The plant's Coulomb friction is M_fr tanh(x2 / 1 rad/s), the model's M_fr sign(x2): rows of a
    slow motor pull M_fr down; without them it is within the goal."""
    setup, _, _, log, truth, _ = puma_run
    data = read_log(log, setup.arm)
    kept = {e.name: e.estimate for e in identify(setup, data).fit.entries if e.name.endswith("M_fr")}
    every = {e.name: e.estimate for e in identify(setup, data, min_speed=0.0).fit.entries if e.name.endswith("M_fr")}
    for name in kept:
        assert abs(kept[name] / truth[name] - 1) <= GOAL, f"{name}: {kept[name]} vs {truth[name]}"
        assert every[name] < kept[name], f"{name}: slow rows should lower M_fr ({every[name]} vs {kept[name]})"


def test_excitation_stays_in_the_limits_and_is_well_conditioned(puma_run):
    setup, ex, trajectory, _, _, _ = puma_run
    assert ex.condition <= MAX_CONDITION, f"condition number {ex.condition:.3g} > {MAX_CONDITION}"
    ref = load_trajectory(trajectory, setup)
    centre, half, speed = bounds(setup)
    assert np.all(np.abs(ref.q - centre) <= half / 0.85 + 1e-9), np.abs(ref.q - centre).max(axis=0)
    assert np.all(np.abs(ref.qd) <= speed / 0.85), np.abs(ref.qd).max(axis=0)
    q, qd, qdd = ex.evaluate(np.array([0.0, ex.duration]))
    assert np.allclose(qd, 0, atol=1e-12) and np.allclose(qdd, 0, atol=1e-12) and np.allclose(q[0], q[1])


def test_declared_limits_bound_the_excitation(tmp_path):
    from codegen.description.reader import setup_from_dict
    from tests.arms import prismatic_dict
    d = prismatic_dict()
    d["fluid"] = {"density": 1000.0, "viscosity": 1e-3}
    limits = [(-0.3, 0.5, 0.6), (-0.2, 0.2, 0.4), (0.0, 0.08, 0.1), (-1.0, 1.0, 1.5)]
    for link, (lo, hi, v) in zip(d["link"], limits):
        link["limit"] = {"lower": lo, "upper": hi, "velocity": v}
    setup = setup_from_dict(d, "cartesian4")
    ex = excite(setup, 3.0, starts=1)
    path = tmp_path / "x.toml"
    path.write_text(trajectory_text(setup, ex))
    check_limits(setup, load_trajectory(path, setup), str(path))       # raises when a joint leaves its limits


def test_cli_writes_the_identified_file_that_reads_back(puma_run, tmp_path, capsys):
    setup, _, _, log, _, _ = puma_run
    out = tmp_path / "out"
    assert main(["identify", "--log", str(log), "--out", str(out)]) == 0
    result = json.loads((out / "identification.json").read_text())
    assert (out / "identification.png").stat().st_size > 10_000
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        new = load_setup(out / "puma3_identified.toml")
    names = [e["name"] for e in result["entries"]]
    values = {e.name: e.nominal for e in arm_entries(new.arm, names=names)}
    for e in result["entries"]:
        if e["identifiable"] and not e["name"].endswith("_scale"):
            assert values[e["name"]] == e["estimate"], (e["name"], values[e["name"]], e["estimate"])
        elif not e["identifiable"] and not e["combination"] and not e["name"].endswith("_scale"):
            assert values[e["name"]] == e["nominal"], e["name"]
    scale = next(e for e in result["entries"] if e["name"] == "link[2].fluid.added_mass_scale")
    ratio = np.array(new.arm.links[2].fluid.added_mass) / np.where(
        np.array(setup.arm.links[2].fluid.added_mass) == 0, np.nan, np.array(setup.arm.links[2].fluid.added_mass))
    assert np.allclose(ratio[np.isfinite(ratio)], scale["estimate"], rtol=1e-12)
    text = (out / "puma3_identified.toml").read_text()
    assert "not identifiable from this log" in text and "identified only as drive[0].k_v" in text
    printed = capsys.readouterr().out
    assert "link[0].fluid.cd_transverse" in printed and "no: no effect" in printed


def test_harness_log_reads_like_the_recorded_one(puma_run, tmp_path):
    setup, _, _, _, _, (t, q, x2, current) = puma_run
    n = setup.arm.n
    rows = np.column_stack([t, q, x2, current, np.zeros((len(t), 3 * n + 4))])
    path = tmp_path / "extended_observer.csv"
    write_log(path, log_columns(n), rows[:2000])
    log = read_log(path, setup.arm)
    assert log.kind == "harness"
    assert np.array_equal(log.q, q[:2000]) and np.array_equal(log.x2, x2[:2000])
    assert np.array_equal(log.current, current[:2000])


def synthetic(rows=400, seed=0):
    rng = np.random.default_rng(seed)
    entries = identifiable_entries(default_setup().arm)[:5]
    y = rng.normal(size=(rows, 5))
    y[:, 1] = 0.0                      # no effect
    y[:, 4] = 3.0 * y[:, 3]            # collinear with 3
    theta = np.array([1.0, 2.0, 0.5, 0.7, 0.2])
    return y, theta, entries, rng


def test_fit_names_zero_and_collinear_columns_and_recovers_the_rest():
    y, theta, entries, rng = synthetic()
    entries = [replace(e, nominal=1.0) for e in entries]
    tau0 = rng.normal(size=len(y))
    tau = tau0 + y @ theta
    joint = np.zeros(len(y), dtype=int)
    f = fit(y, tau0, tau, joint, entries)
    e = f.entries
    assert not e[1].identifiable and "no effect" in e[1].reason
    assert e[0].identifiable and e[2].identifiable
    assert abs(e[0].estimate - 1.0) < 1e-9 and abs(e[2].estimate - 0.5) < 1e-9
    pair = [x for x in (e[3], e[4]) if x.combination]
    other = [x for x in (e[3], e[4]) if not x.combination]
    assert len(pair) == 1 and not other[0].identifiable and "collinear" in other[0].reason
    # the combination theta_3 + 3 theta_4 = 1.3 (or theta_4 + theta_3 / 3), whichever carries it
    want = 0.7 + 3 * 0.2 if pair[0] is e[3] else 0.2 + 0.7 / 3
    assert abs(pair[0].combination_value - want) < 1e-9, (pair[0].combination, pair[0].combination_value, want)


def test_noisy_column_is_demoted_by_its_standard_error():
    y, theta, entries, rng = synthetic(seed=1)
    entries = [replace(e, nominal=1.0) for e in entries]
    y[:, 2] *= 1e-4                                       # a column the noise swamps
    tau = y @ theta + 0.05 * rng.normal(size=len(y))
    f = fit(y, np.zeros(len(y)), tau, np.zeros(len(y), dtype=int), entries)
    assert not f.entries[2].identifiable and ("standard error" in f.entries[2].reason or "bound" in f.entries[2].reason)
    assert f.entries[2].estimate == 1.0                  # the file's value, not a noisy number
    assert f.entries[0].identifiable and abs(f.entries[0].estimate - 1.0) < 0.05


def test_sidecar_of_a_urdf_arm_is_written_and_reads_back(tmp_path):
    import importlib.metadata
    files = importlib.metadata.files("example-robot-data") or []
    found = [f for f in files if str(f).endswith("so_arm_description/urdf/so100.urdf")]
    if not found:
        pytest.skip("example-robot-data does not ship the SO-100")
    urdf = found[0].locate()
    hydro = Path(__file__).resolve().parent.parent / "examples" / "urdf" / "so100.hydro.toml"
    setup = load_setup(urdf, hydro)
    from codegen.identification.fit import EntryFit
    fitted = [EntryFit(e.name, e.unit, e.nominal, e.nominal * (1.1 + 0.01 * k), 0.001, k % 3 != 0,
                       "" if k % 3 else "test: kept")
              for k, e in enumerate(identifiable_entries(setup.arm))]
    text = identified_text(hydro.read_text(), setup, fitted)
    assert tomllib.loads(text)["link"][setup.link_names[1]]["fluid"]
    side = tmp_path / "so100_identified.toml"
    side.write_text(text)
    check_written(setup, load_setup(urdf, side), fitted)


def test_bad_inputs_exit_2_and_write_nothing(puma_run, tmp_path, capsys):
    _, _, _, log, _, _ = puma_run
    out = tmp_path / "out"
    lines = log.read_text().splitlines()[:3000]
    cases = {
        "missing": ("\n".join([lines[0].replace(",I2 [A]", "")] + [",".join(l.split(",")[:6] + l.split(",")[7:])
                                                                     for l in lines[1:]]), "I2"),
        "time": ("\n".join(lines[:10] + [lines[5]] + lines[10:]), "time is not increasing"),
        "unit": (lines[0].replace("q1 [rad]", "q1 [deg]") + "\n" + "\n".join(lines[1:]), "q1"),
    }
    for name, (text, fragment) in cases.items():
        bad = tmp_path / f"{name}.csv"
        bad.write_text(text + "\n")
        assert main(["identify", "--log", str(bad), "--out", str(out)]) == 2, name
        err = capsys.readouterr().err
        assert fragment in err and "Traceback" not in err, (name, err)
        assert not out.exists(), name
    assert main(["identify", "--log", str(log), "--window", "0:99", "--out", str(out)]) == 2
    assert "outside the log" in capsys.readouterr().err and not out.exists()
    with pytest.raises(SystemExit) as exc:
        main(["identify", "--log", str(log), "--frobnicate", "--out", str(out)])
    assert exc.value.code == 2 and not out.exists()
