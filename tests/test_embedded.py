"""Embedded target: single precision without promotion, the emulated Cortex-M4F run, the report."""
import json
import re
import subprocess

import numpy as np
import pytest

import codegen
from codegen.cli import REPO
from codegen.embedded import SP_TOL, build_firmware, record_vectors, run_qemu, write_vectors_header
from codegen.harness_io import read_log, write_reference, write_scenario
from codegen.report import M4F, SINGLE, STRICT
from codegen.run import build_harness, error_stats, run_harness
from codegen.simulate import RUNS, initial_plant_state
from codegen.trajectory import reference

from tools import require_tools

pytestmark = pytest.mark.filterwarnings("ignore:.*triangle inequality")

FLOAT_LIBM = {"sinf", "cosf", "tanf", "tanhf", "sqrtf", "fabsf", "fmaxf", "fminf", "expf", "logf", "atan2f"}
VECTORS = 1000
MAX_SKIPPED = 10               # sign-ambiguous vectors (float rounding flips sign(e)) tolerated
FLOAT_LOOP_ERR_MM = 0.25       # |gripper error, float loop - double loop|, every step after the settle time
# During the start from rest the drives pass x2 = 0, where float and double may disagree on the
# sign of the controller's Coulomb compensation (a 0.017 V step): a larger, transient difference.
FLOAT_STARTUP_ERR_MM = 1.0
FLOAT_LOOP_MEDIAN_REL = 0.02   # relative change of the median error, plus
# the float plant's own integration error: q ~ 2.6 rad advances by ~1e-4 rad a step with float
# spacing 2.4e-7 rad, a random walk of ~sqrt(26000) 1.2e-7 = 2e-5 rad, 0.02 mm at 0.86 m reach
FLOAT_LOOP_MEDIAN_ABS_MM = 0.02


def _m4f_objects(folder, tmp_path):
    objs = []
    for src in sorted((REPO / "generated" / folder).glob("*.c")):
        obj = tmp_path / (src.stem + ".o")
        flags = STRICT + (SINGLE if folder.endswith("_float") else [])
        proc = subprocess.run(["arm-none-eabi-gcc", *M4F, *flags, "-O2", "-c", str(src), "-o", str(obj)],
                              capture_output=True, text=True)
        assert proc.returncode == 0 and not proc.stderr, proc.stderr
        objs.append(obj)
    return objs


def _undefined(objs):
    out = subprocess.run(["arm-none-eabi-nm", "-u", *map(str, objs)], capture_output=True, text=True).stdout
    return set(re.findall(r"U (\S+)", out))


def test_float_object_code_has_no_double(tmp_path):
    require_tools("arm-none-eabi-gcc", "arm-none-eabi-nm", "arm-none-eabi-objdump")
    objs = _m4f_objects("puma3_float", tmp_path)
    undefined = _undefined(objs) - {s for s in _undefined(objs) if s.startswith("puma3_")}
    doubles = sorted(s for s in undefined if s.startswith("__aeabi_d") or s in ("__aeabi_f2d", "__aeabi_d2f"))
    assert not doubles, f"double-precision helpers in the float object code: {doubles}"
    assert undefined <= FLOAT_LIBM, f"symbols beyond single-precision libm: {sorted(undefined - FLOAT_LIBM)}"
    asm = subprocess.run(["arm-none-eabi-objdump", "-d", *map(str, objs)], capture_output=True, text=True).stdout
    assert ".f64" not in asm, "double-precision FPU instructions in the float object code"


def test_double_object_code_does_use_soft_double(tmp_path):
    """Control for the test above: the check does find promotion where there is some."""
    require_tools("arm-none-eabi-gcc", "arm-none-eabi-nm")
    undefined = _undefined(_m4f_objects("puma3", tmp_path))
    assert "__aeabi_dmul" in undefined and "sin" in undefined


@pytest.fixture(scope="module")
def vectors():
    arm = codegen.default_arm()
    return record_vectors(arm, reference(arm), VECTORS)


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
    arm = codegen.default_arm()
    ref = reference(arm)
    write_reference(tmp_path / "ref.csv", arm, ref)
    x0 = initial_plant_state(arm, ref)
    exes = {p: build_harness(REPO / "generated" / f, "puma3", tmp_path / f"b_{p}")
            for p, f in (("double", "puma3"), ("float", "puma3_float"))}
    stats = {}
    for run in RUNS:
        write_scenario(tmp_path / f"{run.name}.scenario", arm, run, x0)
        logs = {}
        for p, exe in exes.items():
            run_harness(exe, tmp_path / "ref.csv", tmp_path / f"{run.name}.scenario", tmp_path / f"{run.name}_{p}.csv")
            logs[p] = read_log(tmp_path / f"{run.name}_{p}.csv")[1]
        gap = np.abs(logs["double"][:, -1] - logs["float"][:, -1])
        settled = logs["double"][:, 0] >= arm.scenario.settle
        diff, startup = gap[settled].max(), gap[~settled].max()
        stats[run.name] = {p: error_stats(logs[p], arm.scenario.settle) for p in logs}
        med_d, med_f = stats[run.name]["double"]["median_mm"], stats[run.name]["float"]["median_mm"]
        print(f"{run.name}: max |err_float - err_double| = {diff:.4f} mm after {arm.scenario.settle} s "
              f"({startup:.4f} mm before), median {med_d:.4f} vs {med_f:.4f} mm")
        assert diff < FLOAT_LOOP_ERR_MM, f"{run.name}: float loop departs from double by {diff:.3f} mm"
        assert startup < FLOAT_STARTUP_ERR_MM, f"{run.name}: float start-up departs by {startup:.3f} mm"
        assert abs(med_f - med_d) < FLOAT_LOOP_MEDIAN_REL * med_d + FLOAT_LOOP_MEDIAN_ABS_MM, \
            f"{run.name}: median {med_f:.4f} mm in float vs {med_d:.4f} mm in double"
    for key in ("max_mm", "median_mm"):
        f = [stats[r.name]["float"][key] for r in RUNS[:3]]
        assert f[0] > f[1] > f[2], f"float loop loses the paper's ordering of {key}: {f}"


def test_report_command(tmp_path):
    require_tools("arm-none-eabi-gcc", "qemu-system-arm", "cppcheck", "cmake")
    out = tmp_path / "embedded.json"
    proc = subprocess.run(["python3", "-m", "codegen", "report", "--out", str(out), "--vectors", "200"],
                          capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    rep = json.loads(out.read_text())
    for precision in ("double", "float"):
        step = rep["functions"][precision]["puma3_controller_step"]
        assert step["flash_bytes"] > 0 and step["stack_bytes"] > 0 and step["ops"]["total"] > 0
        assert rep["firmware"][precision]["failures"] == 0
    assert rep["firmware"]["float"]["controller_step_instructions"] < rep["firmware"]["double"]["controller_step_instructions"]
    sa = rep["static_analysis"]
    assert sum(sa["misra_after"].values()) < sum(sa["misra_before"].values())
