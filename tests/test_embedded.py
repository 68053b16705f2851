"""Embedded target: single precision without promotion, the emulated Cortex-M4F run, the report."""
import json
import re
import subprocess
import sys

import numpy as np
import pytest

import codegen
from codegen.embedded.costs import DEVIATIONS, M4F
from codegen.embedded.firmware import build_firmware, run_qemu
from codegen.embedded.vectors import SP_TOL, record_vectors, write_vectors_header
from codegen.simulation.compare import error_stats
from codegen.simulation.harness import Loop, build_harness
from codegen.simulation.harness_io import read_reference, write_reference
from codegen.simulation.closed_loop import RUNS, initial_plant_state
from codegen.simulation.trajectory import reference
from codegen.tools import SINGLE_C_FLAGS, STRICT_C_FLAGS

from conftest import CLAIM_ARMS
from tools import REPO, require_matiec, require_tools

pytestmark = pytest.mark.filterwarnings("ignore:.*triangle inequality")

FLOAT_LIBM = {"sinf", "cosf", "tanf", "tanhf", "sqrtf", "fabsf", "fmaxf", "fminf", "expf", "logf", "atan2f",
              "asinf"}   # asinf: the pitch of the hang mode's log (hang_log's rpy)
VECTORS = 1000
FLASH_GOAL_BYTES = 8192        # float controller_step on the M4F (CasADi's C: 10068 B)
INSTRUCTIONS_GOAL = 1938       # per emulated float controller_step (CasADi's C: 1938)
MAX_SKIPPED = 10               # sign-ambiguous vectors (float rounding flips sign(e)) tolerated
FLOAT_LOOP_ERR_MM = 0.25       # |gripper error, float loop - double loop|, every step after the settle time
# During the start from rest the drives pass x2 = 0, where float and double may disagree on the
# sign of the controller's Coulomb compensation (a 0.017 V step): a larger, transient difference.
FLOAT_STARTUP_ERR_MM = 1.0
FLOAT_LOOP_MEDIAN_REL = 0.02   # relative change of the median error, plus
# the float plant's own integration error: q ~ 2.6 rad advances by ~1e-4 rad a step with float
# spacing 2.4e-7 rad, a random walk of ~sqrt(26000) 1.2e-7 = 2e-5 rad, 0.02 mm at 0.86 m reach
FLOAT_LOOP_MEDIAN_ABS_MM = 0.02


def _m4f_objects(folder, tmp_path, single: bool):
    objs = []
    for src in sorted(folder.glob("*.c")):
        obj = tmp_path / (src.stem + ".o")
        flags = STRICT_C_FLAGS + (SINGLE_C_FLAGS if single else ())
        proc = subprocess.run(["arm-none-eabi-gcc", *M4F, *flags, "-O2", "-c", str(src), "-o", str(obj)],
                              capture_output=True, text=True)
        assert proc.returncode == 0 and not proc.stderr, proc.stderr
        objs.append(obj)
    return objs


def _undefined(objs):
    out = subprocess.run(["arm-none-eabi-nm", "-u", *map(str, objs)], capture_output=True, text=True).stdout
    return set(re.findall(r"U (\S+)", out))


@pytest.mark.parametrize("arm", CLAIM_ARMS)
def test_float_object_code_has_no_double(generated_arms, arm, tmp_path):
    """On every kind of arm (conftest.CLAIM_ARMS): runtime parameters, a vehicle, a URDF chain."""
    require_tools("arm-none-eabi-gcc", "arm-none-eabi-nm", "arm-none-eabi-objdump")
    setup, folder = generated_arms(arm, "float")
    objs = _m4f_objects(folder, tmp_path, single=True)
    undefined = _undefined(objs) - {s for s in _undefined(objs) if s.startswith(f"{setup.arm.name}_")}
    doubles = sorted(s for s in undefined if s.startswith("__aeabi_d") or s in ("__aeabi_f2d", "__aeabi_d2f"))
    assert not doubles, f"{arm}: double-precision helpers in the float object code: {doubles}"
    assert undefined <= FLOAT_LIBM, f"{arm}: symbols beyond single-precision libm: {sorted(undefined - FLOAT_LIBM)}"
    asm = subprocess.run(["arm-none-eabi-objdump", "-d", *map(str, objs)], capture_output=True, text=True).stdout
    assert ".f64" not in asm, f"{arm}: double-precision FPU instructions in the float object code"


def test_double_object_code_does_use_soft_double(tmp_path):
    """Control for the test above: the check does find promotion where there is some."""
    require_tools("arm-none-eabi-gcc", "arm-none-eabi-nm")
    undefined = _undefined(_m4f_objects(REPO / "generated" / "puma3", tmp_path, single=False))
    assert "__aeabi_dmul" in undefined and "sin" in undefined


@pytest.fixture(scope="module")
def vectors():
    setup = codegen.default_setup()
    return record_vectors(setup, reference(setup), VECTORS)


def test_emulated_m4f_controller_matches_host_double(vectors, tmp_path):
    require_tools("arm-none-eabi-gcc", "qemu-system-arm", "cmake")
    write_vectors_header(tmp_path / "vectors.h", vectors, "float")
    elf = build_firmware(REPO / "generated" / "puma3_float", "puma3", tmp_path, tmp_path / "fw")
    r = run_qemu(elf)
    print(r.output, f"-> {r.instructions_per_step:.1f} instructions per controller_step")
    assert r.vectors >= VECTORS
    assert r.skipped <= MAX_SKIPPED, f"{r.skipped} sign-ambiguous vectors (> {MAX_SKIPPED})"
    assert r.failures == 0, f"{r.failures} outputs differ from the host double by more than {SP_TOL:g} relative"
    assert r.exit_code == 0, f"firmware exit status {r.exit_code}: {r.output}"
    assert r.worst_relative <= SP_TOL


def test_host_float_closed_loop_keeps_paper_ordering(tmp_path):
    require_tools("cmake")
    setup = codegen.default_setup()
    write_reference(tmp_path / "ref.csv", setup.arm, reference(setup))
    ref = read_reference(tmp_path / "ref.csv")
    x0 = initial_plant_state(setup, ref)
    loops = {p: Loop(setup, tmp_path / p, build_harness(REPO / "generated" / f, "puma3", tmp_path / f"b_{p}"),
                     tmp_path / "ref.csv", ref, x0) for p, f in (("double", "puma3"), ("float", "puma3_float"))}
    for loop in loops.values():
        loop.folder.mkdir()
    stats = {}
    for run in RUNS:
        logs = {p: loop.run_c(run, run.name) for p, loop in loops.items()}
        gap = np.abs(logs["double"][:, -1] - logs["float"][:, -1])
        settled = logs["double"][:, 0] >= setup.scenario.settle
        diff, startup = gap[settled].max(), gap[~settled].max()
        stats[run.name] = {p: error_stats(logs[p], setup.scenario.settle) for p in logs}
        med_d, med_f = stats[run.name]["double"]["median_mm"], stats[run.name]["float"]["median_mm"]
        print(f"{run.name}: max |err_float - err_double| = {diff:.4f} mm after {setup.scenario.settle} s "
              f"({startup:.4f} mm before), median {med_d:.4f} vs {med_f:.4f} mm")
        assert diff < FLOAT_LOOP_ERR_MM, f"{run.name}: float loop departs from double by {diff:.3f} mm"
        assert startup < FLOAT_STARTUP_ERR_MM, f"{run.name}: float start-up departs by {startup:.3f} mm"
        assert abs(med_f - med_d) < FLOAT_LOOP_MEDIAN_REL * med_d + FLOAT_LOOP_MEDIAN_ABS_MM, \
            f"{run.name}: median {med_f:.4f} mm in float vs {med_d:.4f} mm in double"
    for key in ("max_mm", "median_mm"):
        f = [stats[r.name]["float"][key] for r in RUNS[:3]]
        assert f[0] > f[1] > f[2], f"float loop loses the paper's ordering of {key}: {f}"


def _report(tmp_path, *stages, vectors=200):
    """``python -m codegen report --only STAGE...``: the report's sections are checked one test each
    (they run on different workers); the stage lines it printed, and embedded.json."""
    require_tools("arm-none-eabi-gcc", "qemu-system-arm", "cmake")
    only = [arg for s in stages for arg in ("--only", s)]
    proc = subprocess.run([sys.executable, "-m", "codegen", "report", "--out", str(tmp_path), "--vectors", str(vectors),
                           *only], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    stages = [l for l in proc.stdout.splitlines() if l.startswith("[")]
    return stages, json.loads((tmp_path / "embedded.json").read_text())


def test_report_function_costs(tmp_path):
    lines, rep = _report(tmp_path, "functions")
    assert len(lines) == 2 and all("compiling each function" in l for l in lines), f"stages printed: {lines}"
    assert rep["firmware"] == {} and "static_analysis" not in rep and "plc" not in rep, "--only ran other sections"
    for precision in ("double", "float"):
        step = rep["functions"][precision]["puma3_controller_step"]
        assert step["flash_bytes"] > 0 and step["stack_bytes"] > 0 and step["ops"]["total"] > 0
    step = rep["functions"]["float"]["puma3_controller_step"]
    assert step["flash_bytes"] <= FLASH_GOAL_BYTES, f"float controller_step {step['flash_bytes']} B > {FLASH_GOAL_BYTES}"


def test_report_firmware(tmp_path):
    lines, rep = _report(tmp_path, "firmware")
    assert len(lines) == 3 and "recording 200" in lines[0], f"stages printed: {lines}"
    assert rep["functions"] == {} and "static_analysis" not in rep, "--only ran other sections"
    for precision in ("double", "float"):
        assert rep["firmware"][precision]["failures"] == 0
    fw = rep["firmware"]
    assert fw["float"]["controller_step_instructions"] < fw["double"]["controller_step_instructions"]
    assert fw["float"]["controller_step_instructions"] <= INSTRUCTIONS_GOAL


def test_report_static_analysis(tmp_path):
    require_tools("cppcheck")
    lines, rep = _report(tmp_path, "analysis")
    assert len(lines) == 1 and "static analysis" in lines[0], f"stages printed: {lines}"
    sa = rep["static_analysis"]
    assert sum(sa["misra_after"].values()) < sum(sa["misra_before"].values())
    for key in ("misra_all_double", "misra_all_float"):
        undocumented = set(sa[key]) - set(DEVIATIONS)
        assert not undocumented, f"{key}: MISRA findings outside the deviation table: {sorted(undocumented)}"
    assert sa["gcc_analyzer_all_double"] == sa["gcc_analyzer_all_float"] == 0


def test_report_plc(tmp_path):
    """Without matiec a skip that says so (in CI a failure), not a pass: the section is then empty."""
    require_matiec()
    lines, rep = _report(tmp_path, "plc")
    assert len(lines) == 1 and "PLC" in lines[0], f"stages printed: {lines}"
    assert "skipped" not in rep["plc"], f"matiec is installed, yet the PLC section was skipped: {rep['plc']}"
    blocks = rep["plc"]["blocks"]
    assert "puma3_controller_step" in blocks and all(b["st_ns"] > 0 and b["c_ns"] > 0 for b in blocks.values())


def test_report_refuses_an_unknown_stage(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "codegen", "report", "--out", str(tmp_path), "--only", "misra"],
                          capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 2 and "invalid choice: 'misra'" in proc.stderr, proc.stderr
    assert not list(tmp_path.iterdir()), "a refused report wrote something"
