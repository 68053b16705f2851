"""The build (codegen/build.py): one translation unit per function with the statements of the generated
files, only what a program links, objects cached by content; the harness it links runs the loop as the
CMake build's does."""
import re

import numpy as np
import pytest

import codegen
from codegen import build
from codegen.export.catalog import all_exports
from codegen.export.render import c_context, render, render_units
from codegen.simulation.closed_loop import RUNS
from codegen.simulation.harness import build_harness, prepare_loop

from tools import REPO

pytestmark = pytest.mark.filterwarnings("ignore:.*triangle inequality")


@pytest.fixture(scope="module")
def files():
    setup = codegen.default_setup()
    context = c_context(setup, all_exports(setup))
    return setup, render(setup, all_exports(setup), context=context), render_units(setup, context)


def _bodies(text: str) -> dict[str, str]:
    """function name -> its definition (signature and body), from a generated .c file: the flat
    NAME_fn_eval functions and the static ones they call (the CasADi-convention wrappers name their
    file's zeros array)."""
    found = re.findall(r"\n((static )?int (\w+)\((?:[^;{])*\)\n\{\n.*?\n\})", text, flags=re.S)
    return {name: body for body, static, name in found if static or name.endswith("_eval")}


def test_units_hold_the_statements_of_the_generated_files(files):
    """Every function of NAME.c and NAME_sim.c is, statement for statement, in its own unit (with the
    static functions it calls), and the units' header is the generated NAME.h."""
    setup, generated, units = files
    name = setup.arm.name
    assert units[f"{name}.h"] == generated[f"{name}.h"]
    whole = {**_bodies(generated[f"{name}.c"]), **_bodies(generated[f"{name}_sim.c"])}
    assert len(whole) >= 18, "the pattern found the functions"
    found = {}
    for fname, text in units.items():
        if fname.endswith(".c"):
            found.update(_bodies(text))
    assert found == whole, f"differ: {sorted(k for k in whole if found.get(k) != whole[k])}"


def test_a_program_links_only_the_functions_it_calls(files):
    setup, _, units = files
    name = setup.arm.name
    jobs = build.plan(name, units, REPO, ("uwharness", "libuwh.so"))
    generated = {j.label for j in jobs if j.label.startswith(name + "_")}
    assert generated == {f"{name}_{fn}.c" for fn in build.LOOP_FUNCTIONS}
    assert f"{name}_plant_step_batch.c" in units and f"{name}_regressor.c" in units, "the units have every function"
    levels = {j.label: next(f for f in j.flags if f.startswith("-O")) for j in jobs}
    assert levels[f"{name}_plant_step.c"] == build.OPT_LEVEL["plant_step"] and levels["loop.c"] == "-O3"


def test_the_cache_compiles_a_function_once_and_again_only_when_it_changes(files, tmp_path, monkeypatch):
    setup, _, units = files
    name = setup.arm.name
    monkeypatch.setenv(build.CACHE_ENV, str(tmp_path / "cache"))
    _, first = build.build(name, units, tmp_path / "a", ("libuwh.so",))
    assert all(s is not None for s, _ in first.compiled.values()), "a cold cache compiles everything"
    built, again = build.build(name, units, tmp_path / "b", ("libuwh.so",))
    assert all(s is None for s, _ in again.compiled.values()), f"compiled again: {again.compiled}"
    assert built["libuwh.so"].is_file()
    changed = dict(units)
    changed[f"{name}_gripper.c"] = units[f"{name}_gripper.c"] + "\n/* changed */\n"
    _, third = build.build(name, changed, tmp_path / "c", ("libuwh.so",))
    fresh = sorted(label for label, (s, _) in third.compiled.items() if s is not None)
    assert fresh == [f"{name}_gripper.c"], fresh


def test_the_harness_it_links_runs_as_the_cmake_build(tmp_path, monkeypatch):
    """uwharness of the build module and of c_harness/CMakeLists.txt on the same generated folder: the
    same log, bit for bit (the flags differ only in the plant's optimisation level)."""
    monkeypatch.setenv(build.CACHE_ENV, str(tmp_path / "cache"))
    setup = codegen.default_setup()
    loop = prepare_loop(setup, tmp_path / "loop")
    run = RUNS[3]
    ours = loop.run_c(run, "ours")
    cmake = build_harness(tmp_path / "loop" / "generated" / setup.arm.name, setup.arm.name, tmp_path / "cmake")
    theirs = type(loop)(loop.setup, loop.folder, cmake, loop.ref_csv, loop.ref, loop.x0).run_c(
        run, "theirs")
    assert np.array_equal(ours, theirs), f"max |difference| {np.abs(ours - theirs).max():.3e}"
