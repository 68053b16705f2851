"""Generated C: strict compile, loaded back, agrees with in-process CasADi; generated/ not stale."""
import ctypes
import subprocess

import casadi as ca
import numpy as np
import pytest

import codegen
from codegen.commands.generate import default_folder
from codegen.export.catalog import all_exports
from codegen.export.render import render, write

from cbuild import compile_shared
from tools import REPO

pytestmark = pytest.mark.filterwarnings("ignore:.*triangle inequality")

C_REL_TOL = 1e-12     # |C - CasADi| / max(1, max|CasADi|), per output
STATES = 50


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    setup = codegen.default_setup()
    out = tmp_path_factory.mktemp("gen")
    exports = all_exports(setup)
    write(render(setup, exports), out)
    lib = compile_shared(out, out / "libpuma3.so")
    return setup.arm, exports, lib


def _random_inputs(f, rng, zero_velocity):
    args = []
    for i in range(f.n_in()):
        name = f.name_in(i)
        x = rng.uniform(-2, 2, f.size_in(i))
        if zero_velocity and name in ("qd", "v0", "w0", "dw0", "a0"):
            x = np.zeros(f.size_in(i))
        args.append(x)
    return args


def test_generated_c_matches_casadi(built):
    arm, exports, lib = built
    rng = np.random.default_rng(42)
    for e in exports:
        f = e.function
        c = ca.external(f.name(), str(lib))
        worst = 0.0
        for k in range(STATES):
            args = _random_inputs(f, rng, zero_velocity=(k % 5 == 0))
            ref = [np.array(r) for r in f(*args)] if f.n_out() > 1 else [np.array(f(*args))]
            got = [np.array(r) for r in c(*args)] if f.n_out() > 1 else [np.array(c(*args))]
            for j, (r, g) in enumerate(zip(ref, got)):
                assert np.all(np.isfinite(g)), f"{f.name()} output {f.name_out(j)} not finite at state {k}"
                err = np.abs(r - g).max() / max(1.0, np.abs(r).max())
                worst = max(worst, err)
                assert err <= C_REL_TOL, (f"{f.name()} output {f.name_out(j)}, state {k}: relative "
                                          f"difference {err:.2e} > {C_REL_TOL:g}")
        print(f"{f.name()}: worst relative C-vs-CasADi difference {worst:.1e}")


def test_flat_wrapper_matches(built):
    """NAME_eval through ctypes, as a C caller would use it."""
    arm, exports, lib = built
    dll = ctypes.CDLL(str(lib))
    dbl3 = ctypes.c_double * 3
    q, qd, qdd = dbl3(0.1, -0.5, 0.9), dbl3(0.3, 0.2, -1.0), dbl3(1.0, 2.0, -3.0)
    zero = dbl3(0, 0, 0)
    tau = dbl3()
    assert dll.puma3_rnea_eval(q, qd, qdd, zero, zero, zero, zero, tau, None) == 0
    ref = np.array(codegen.inverse_dynamics(arm)(q=list(q), qd=list(qd), qdd=list(qdd))["tau"]).ravel()
    assert np.abs(np.array(tau[:]) - ref).max() <= C_REL_TOL * max(1.0, np.abs(ref).max())


@pytest.mark.parametrize("precision", ["double", "float"])
def test_generated_folder_is_up_to_date(precision):
    setup = codegen.default_setup()
    arm = setup.arm
    files = render(setup, all_exports(setup), precision)
    committed = REPO / default_folder(arm.name, precision)
    stale = [name for name, text in files.items()
             if not (committed / name).exists() or (committed / name).read_text() != text]
    extra = sorted(p.name for p in committed.iterdir() if p.name not in files)
    assert not stale and not extra, (f"generated/{arm.name} is stale ({stale}) or has extra files ({extra}): "
                                     f"run `python -m codegen generate --precision {precision}` and commit")


def test_generation_is_deterministic():
    setup = codegen.default_setup()
    assert render(setup, all_exports(setup)) == render(setup, all_exports(setup))


def test_cmake_builds_generated_library(tmp_path):
    src = REPO / "generated" / "puma3"
    build = tmp_path / "build"
    for cmd in (["cmake", "-S", str(src), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release"],
                ["cmake", "--build", str(build)]):
        proc = subprocess.run(cmd, capture_output=True, text=True)
        assert proc.returncode == 0, proc.stdout + proc.stderr
    assert (build / "libpuma3.a").exists()


@pytest.mark.parametrize("folder", ["puma3", "puma3_float"])
def test_generated_code_uses_only_math_h(folder):
    for path in (REPO / "generated" / folder).glob("*.[ch]"):
        includes = [l.strip() for l in path.read_text().splitlines() if l.strip().startswith("#include")]
        assert set(includes) <= {"#include <math.h>", '#include "puma3.h"', '#include "puma3_casadi.h"'}, \
            f"{path.name}: {includes}"
        assert "malloc" not in path.read_text(), f"{path.name} mentions malloc"


@pytest.mark.parametrize("folder", ["puma3", "puma3_float"])
def test_no_static_mutable_state(folder):
    """Reentrancy: every file-scope static object in the generated code is const."""
    for path in (REPO / "generated" / folder).glob("*.c"):
        for line in path.read_text().splitlines():
            if line.startswith("static ") and "(" not in line.split("=")[0]:
                assert line.startswith("static const "), f"{path.name}: mutable static: {line}"
