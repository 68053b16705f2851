"""Generated C: emitted from CasADi's instruction list, strict compile, loaded back, bit-identical to
in-process CasADi and to CasADi's own code generator; generated/ not stale."""
import ctypes
import os
import shutil
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import codegen
from codegen.commands.generate import default_folder, generate
from codegen.export.c_source import casadi_reference
from codegen.export.catalog import all_exports
from codegen.export.ir import UnsupportedOperation, kernel
from codegen.export.render import MANIFEST, render, write
from codegen.export.stale import compare_folders

from cbuild import call_flat, casadi_outputs, compile_shared, random_inputs
from conftest import CLAIM_CASES
from tools import REPO

pytestmark = pytest.mark.filterwarnings("ignore:.*triangle inequality")

C_VS_CASADI_TOL = 0.0     # the same IEEE operations in the same order: bit for bit
STATES = 50


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    setup = codegen.default_setup()
    out = tmp_path_factory.mktemp("gen")
    exports = all_exports(setup)
    write(render(setup, exports), out)
    lib = compile_shared(out, out / "libpuma3.so")
    return setup, exports, ctypes.CDLL(str(lib))


def test_generated_c_equals_casadi_bit_for_bit(built):
    setup, exports, dll = built
    rng = np.random.default_rng(42)
    for e in exports:
        f = e.function
        for k in range(STATES):
            args = random_inputs(f, rng, zero_velocity=(k % 5 == 0))
            for j, (ref, got) in enumerate(zip(casadi_outputs(f, args), call_flat(dll, f, args))):
                assert np.all(np.isfinite(got)), f"{f.name()} output {f.name_out(j)} not finite at state {k}"
                err = np.abs(ref - got).max()
                assert err <= C_VS_CASADI_TOL, (f"{f.name()} output {f.name_out(j)}, state {k}: |C - CasADi| = "
                                                f"{err:.3e} (> {C_VS_CASADI_TOL:g})")


def test_generated_c_equals_casadis_own_code_generator(built, tmp_path):
    """CasADi's C for the same functions, compiled with the same flags, loaded with casadi.external."""
    setup, exports, dll = built
    files = casadi_reference([e.function for e in exports], "reference")
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    lib = tmp_path / "libreference.so"
    proc = subprocess.run(["gcc", "-O2", "-fPIC", "-shared", "-o", str(lib), str(tmp_path / "reference.c"), "-lm"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    rng = np.random.default_rng(7)
    for e in exports:
        f = e.function
        ref_f = ca.external(f.name(), str(lib))
        for k in range(10):
            args = random_inputs(f, rng, zero_velocity=(k == 0))
            for j, (ref, got) in enumerate(zip(casadi_outputs(ref_f, args), call_flat(dll, f, args))):
                assert np.array_equal(ref, got), f"{f.name()} output {f.name_out(j)} differs from CasADi's C at {k}"


def test_casadi_calling_convention_reads_null_inputs_as_zero_and_skips_null_outputs(built):
    setup, exports, dll = built
    f = codegen.inverse_dynamics(setup.arm)
    dbl3 = ctypes.c_double * 3
    q, qd, qdd = dbl3(0.1, -0.5, 0.9), dbl3(0.3, 0.2, -1.0), dbl3(1.0, 2.0, -3.0)
    tau = dbl3()
    args = (ctypes.POINTER(ctypes.c_double) * 7)(ctypes.cast(q, ctypes.POINTER(ctypes.c_double)),
                                                   ctypes.cast(qd, ctypes.POINTER(ctypes.c_double)),
                                                   ctypes.cast(qdd, ctypes.POINTER(ctypes.c_double)))
    res = (ctypes.POINTER(ctypes.c_double) * 1)(ctypes.cast(tau, ctypes.POINTER(ctypes.c_double)))
    assert dll.puma3_rnea(args, res, None, None, 0) == 0
    ref = np.array(f(q=list(q), qd=list(qd), qdd=list(qdd))["tau"]).ravel()   # vehicle inputs zero
    assert np.array_equal(np.array(tau[:]), ref)
    res[0] = None
    assert dll.puma3_rnea(args, res, None, None, 0) == 0, "a null output is skipped"


def test_a_null_output_is_skipped_and_the_others_are_unchanged(built):
    """controller_step (four outputs) in CasADi's convention: with one res entry null, the other
    outputs are bit for bit those of the full call, and the detached buffer is never written."""
    setup, exports, dll = built
    f = next(e.function for e in exports if e.function.name() == "puma3_controller_step")
    rng = np.random.default_rng(3)
    inputs = [np.ascontiguousarray(a, dtype=float) for a in random_inputs(f, rng, zero_velocity=False)]
    ptr = ctypes.POINTER(ctypes.c_double)
    args = (ptr * f.n_in())(*[a.ctypes.data_as(ptr) for a in inputs])
    sentinel = -12345.678

    def call(skip=None):
        outs = [np.full(f.numel_out(j), sentinel) for j in range(f.n_out())]
        res = (ptr * f.n_out())(*[None if j == skip else o.ctypes.data_as(ptr) for j, o in enumerate(outs)])
        assert getattr(dll, f.name())(args, res, None, None, 0) == 0
        return outs

    full = call()
    assert all(not np.any(o == sentinel) for o in full), "the full call left an output unwritten"
    for skip in range(f.n_out()):
        outs = call(skip)
        assert np.all(outs[skip] == sentinel), f"output {f.name_out(skip)} was written through a null res entry"
        for j in range(f.n_out()):
            if j != skip:
                assert np.array_equal(outs[j], full[j]), f"output {f.name_out(j)} differs when {f.name_out(skip)} is null"


def test_unknown_operation_is_refused_by_name():
    x = ca.SX.sym("x")
    f = ca.Function("uses_acos", [x], [ca.acos(x)])
    with pytest.raises(UnsupportedOperation, match=r"uses_acos: CasADi operation OP_ACOS"):
        kernel(f)


def test_structurally_zero_outputs_are_written_dense():
    """An output with structural zeros (a sparse Jacobian) is emitted dense: the zeros are stores."""
    x = ca.SX.sym("x", 2)
    f = ca.Function("sparse", [x], [ca.jacobian(ca.vertcat(x[0] ** 2, ca.sin(x[1])), x)])
    assert not f.sparsity_out(0).is_dense()
    k = kernel(f)
    assert sorted(k.zeros) == [(0, 1), (0, 2)], k.zeros
    assert {op.index for op in k.ops if op.code == "output"} == {0, 3}


@pytest.mark.parametrize("precision", ["double", "float"])
def test_generated_folder_is_up_to_date(precision, tmp_path):
    """The committed folder against a fresh generation, as ``check`` compares (export.stale)."""
    setup = codegen.default_setup()
    committed = REPO / default_folder(setup.arm.name, precision)
    generate(setup, tmp_path / "fresh", precision)
    stale = [d.describe() for d in compare_folders(tmp_path / "fresh", committed)]
    extra = sorted(p.name for p in committed.iterdir() if not (tmp_path / "fresh" / p.name).exists())
    assert not stale and not extra, (f"generated/{setup.arm.name} is stale ({stale}) or has extra files ({extra}): "
                                     f"run `python -m codegen generate --precision {precision}` and commit")


@pytest.mark.parametrize("arm, options", [(None, ()), ("examples/arms/cartesian4.toml", ("--precision", "float")),
                                           ("examples/arms/cartesian4.toml", ("--target", "st"))],
                         ids=["puma3", "cartesian4-float", "cartesian4-st"])
def test_generation_is_deterministic(tmp_path, arm, options):
    """Two separate processes with different hash seeds (set and dict order, ids), run from different
    working folders, with the arm file given relative in one and absolute in the other, writing into
    different output folders (relative, absolute and nested), write the same bytes."""
    runs = [(tmp_path / "one", "1", "out", arm), (tmp_path / "two" / "deeper", "2", str(tmp_path / "else" / "model"),
                                                  str(REPO / arm) if arm else None)]
    folders = []
    for cwd, seed, out, arm_arg in runs:
        cwd.mkdir(parents=True)
        if arm_arg and not Path(arm_arg).is_absolute():          # a relative path, as from the user's checkout
            (cwd / arm_arg).parent.mkdir(parents=True)
            shutil.copy(REPO / arm_arg, cwd / arm_arg)
        proc = subprocess.run([sys.executable, "-m", "codegen", "generate", *([arm_arg] if arm_arg else []), *options,
                               "--out", out], cwd=cwd, capture_output=True, text=True,
                              env={**os.environ, "PYTHONHASHSEED": seed, "PYTHONPATH": str(REPO)})
        assert proc.returncode == 0, proc.stderr
        written = cwd / out if not Path(out).is_absolute() else Path(out)
        folders.append({p.name: p.read_bytes() for p in sorted(written.iterdir())})
    assert folders[0].keys() == folders[1].keys(), (sorted(folders[0]), sorted(folders[1]))
    differ = [name for name in folders[0] if folders[0][name] != folders[1][name]]
    assert not differ, f"generate wrote different bytes from two folders and processes: {differ}"


def test_cmake_builds_generated_library(tmp_path):
    src = REPO / "generated" / "puma3"
    build = tmp_path / "build"
    for cmd in (["cmake", "-S", str(src), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release"],
                ["cmake", "--build", str(build)]):
        proc = subprocess.run(cmd, capture_output=True, text=True)
        assert proc.returncode == 0, proc.stdout + proc.stderr
    assert (build / "libpuma3.a").exists()


@pytest.mark.parametrize("arm,precision", CLAIM_CASES)
def test_generated_code_uses_only_math_h(generated_arms, arm, precision):
    """Every generated file of every kind of arm (conftest.CLAIM_ARMS): no include beyond <math.h>,
    <stddef.h> and its own header, no malloc."""
    setup, folder = generated_arms(arm, precision)
    files = sorted(folder.glob("*.[ch]"))
    assert len(files) >= 3, f"{arm}: only {[p.name for p in files]} generated"
    for path in files:
        includes = [l.strip() for l in path.read_text().splitlines() if l.strip().startswith("#include")]
        assert set(includes) <= {"#include <math.h>", "#include <stddef.h>", f'#include "{setup.arm.name}.h"'}, \
            f"{arm} {precision}, {path.name}: {includes}"
        assert "malloc" not in path.read_text(), f"{arm} {precision}, {path.name} mentions malloc"


@pytest.mark.parametrize("arm,precision", CLAIM_CASES)
def test_no_static_mutable_state(generated_arms, arm, precision):
    """Reentrancy: no file-scope or function-scope static object that is not const, on every kind of arm."""
    for path in generated_arms(arm, precision)[1].glob("*.c"):
        for line in path.read_text().splitlines():
            if line.strip().startswith("static ") and "(" not in line.split("=")[0]:
                assert line.strip().startswith("static const "), f"{arm} {precision}, {path.name}: mutable static: {line}"


def test_generation_removes_the_files_it_owned_and_nothing_else(tmp_path):
    """The manifest lists what generation wrote: a file of the older layout goes, a user's file stays."""
    out = tmp_path / "model"
    write({"arm.c": "old", "arm_old.c": "old layout"}, out)
    (out / "notes.txt").write_text("the user's")
    write({"arm.c": "new"}, out)
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST, "arm.c", "notes.txt"]
    assert (out / MANIFEST).read_text() == "arm.c\n" and (out / "arm.c").read_text() == "new"


def test_a_folder_of_the_layout_before_the_manifest_loses_only_its_marked_batch_file(tmp_path):
    old, mine = tmp_path / "old", tmp_path / "mine"
    for folder, text in ((old, "/* puma3_batch.c ...\n * Generated by uwcodegen 0.2.0 from puma3.toml */\n"),
                         (mine, "/* my own batch code */\n")):
        folder.mkdir()
        (folder / "puma3.h").write_text("/* header */\n")
        (folder / "puma3_batch.c").write_text(text)
        write({"puma3.h": "new"}, folder)
    assert not (old / "puma3_batch.c").exists(), "the older layout's generated file should be removed"
    assert (mine / "puma3_batch.c").exists(), "a file without the generator's mark is the user's: kept"


def test_a_manifest_naming_a_path_outside_the_folder_removes_nothing_there(tmp_path):
    out = tmp_path / "model"
    out.mkdir()
    (tmp_path / "keep.c").write_text("outside")
    (out / MANIFEST).write_text("../keep.c\n")
    write({"arm.c": "new"}, out)
    assert (tmp_path / "keep.c").exists()
