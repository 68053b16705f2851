"""The differential fuzzer of the emitters (fuzz/emitters.py), bounded for CI: random SX functions
over every IR operation, C against in-process CasADi and ST (matiec) against the C, bit for bit.
Long run: python fuzz/emitters.py --functions 10000 --batch 250 --out /tmp/emfuzz"""
import importlib.util
import math
import sys

import pytest

from codegen.embedded.plc import find_matiec
from codegen.export.st_emitter import MATIEC_LITERAL_RANGE, st_literal
from codegen.paths import ToolMissing

from tools import REPO, require_matiec, require_tools

pytestmark = pytest.mark.filterwarnings("ignore:.*triangle inequality")

CI_FUNCTIONS = 200        # random functions per CI run, one translation unit / ST file
CI_SEED = 1
SHOWN = 3                 # findings quoted in a failure message


def _emitters():
    spec = importlib.util.spec_from_file_location("emitters", REPO / "fuzz" / "emitters.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["emitters"] = module          # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def emitters():
    return _emitters()


@pytest.fixture(scope="module")
def tally(emitters, tmp_path_factory):
    require_tools("gcc")
    try:
        find_matiec()
        with_st = True
    except ToolMissing:           # test_st_... skips (or fails in CI) with the way to get matiec
        with_st = False
    result = emitters.fuzz(CI_FUNCTIONS, CI_FUNCTIONS, CI_SEED, tmp_path_factory.mktemp("emfuzz"), with_st)
    print(f"emitter fuzz: {result.functions} functions (C {result.c_functions}, ST {result.st_functions}), "
          f"{result.comparisons} values compared ({result.nan} NaN), {len(result.findings)} findings, "
          f"{result.seconds:.0f} s")
    return result


def _findings(tally, emitter):
    found = [f for f in tally.findings if f["emitter"] == emitter]
    return f"{len(found)} disagreements, first {SHOWN}: {found[:SHOWN]}"


def test_c_emitter_equals_casadi_bit_for_bit(tally):
    assert tally.c_functions == CI_FUNCTIONS
    assert not [f for f in tally.findings if f["emitter"] == "c"], _findings(tally, "c")


def test_every_ir_operation_is_drawn(emitters, tally):
    missing = set(emitters.ARITY) - set(tally.codes)
    assert not missing, f"operations of the IR that no random function used: {sorted(missing)}"
    assert tally.nan < tally.comparisons / 2, f"{tally.nan} of {tally.comparisons} values NaN: a weak comparison"


def test_st_emitter_equals_c_bit_for_bit(tally):
    require_matiec()
    assert tally.st_functions > CI_FUNCTIONS / 2, f"only {tally.st_functions} functions through ST"
    assert not [f for f in tally.findings if f["emitter"] == "st"], _findings(tally, "st")


@pytest.mark.parametrize("value", [1e300, -1e300, 1.7976931348623157e308, 1e-300, -2.2250738585072014e-308,
                                   5e-324, -5e-324, 1e-40, 3e38])
def test_st_literal_outside_matiec_range_is_an_exact_product(value):
    """matiec refuses an LREAL literal outside float's range (found by the fuzzer): such a constant
    is written as a product of powers of two whose left-to-right value is exactly the double."""
    text = st_literal(value)
    factors = text.strip("()").split(" * ")
    low, high = MATIEC_LITERAL_RANGE
    assert all(low <= abs(float(f)) <= high or float(f) == 0 for f in factors[1:]), text
    assert 0.5 <= abs(float(factors[0])) < 1, text
    product = float(factors[0])
    for f in factors[1:]:
        product *= float(f)
    assert product == value and math.copysign(1, product) == math.copysign(1, value), f"{text} = {product!r}"


def test_fmax_fmin_ties_and_nan_as_casadi(tmp_path):
    """The fuzzer's first finding: on a tie of +0 and -0 CasADi's fmax/fmin return x (the C
    returned y). Every ordered pair of {+0, -0, 1, NaN}, C against CasADi bit for bit."""
    import ctypes

    import casadi as ca
    import numpy as np

    import codegen
    from cbuild import call_flat, casadi_outputs, compile_shared
    from codegen.export.render import Export, Port, render, write

    require_tools("gcc")
    a, b = ca.SX.sym("a"), ca.SX.sym("b")
    f = ca.Function("puma3_ties", [ca.vertcat(a, b)], [ca.vertcat(ca.fmax(a, b), ca.fmin(a, b))], ["x"], ["y"])
    write(render(codegen.default_setup(), [Export(f, "ties", (Port("x", "-", ""),), (Port("y", "-", ""),))]),
          tmp_path / "c")
    (tmp_path / "c" / "CMakeLists.txt").unlink()
    dll = ctypes.CDLL(str(compile_shared(tmp_path / "c", tmp_path / "libties.so")))
    values = (0.0, -0.0, 1.0, math.nan)
    for x in values:
        for y in values:
            got, = call_flat(dll, f, [np.array([x, y])])
            want, = casadi_outputs(f, [np.array([x, y])])
            same = (np.isnan(got) & np.isnan(want)) | (got.view(np.uint64) == want.view(np.uint64))
            assert same.all(), f"fmax, fmin of ({x!r}, {y!r}): C {got.tolist()}, CasADi {want.tolist()}"
