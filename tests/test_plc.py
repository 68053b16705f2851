"""The PLC target: Structured Text compiled by a real IEC 61131-3 compiler (matiec), every function
block bit-identical to the C in LREAL, the ST controller in the closed loop, the PLCopen XML valid
against its schema, the controller block parsed by blark; reserved names and unknown operations."""
import subprocess
import sys

import casadi as ca
import pytest

import codegen
from codegen.description.load import load_setup
from codegen.embedded.plc import compare_blocks, compile_st, controller_shim
from codegen.export.catalog import all_exports
from codegen.export.ir import UnsupportedOperation, kernel
from codegen.export.render import Export, Port, render_st
from codegen.export.st_emitter import RESERVED, st_function_block, st_literal, st_name
from codegen.simulation.closed_loop import RUNS
from codegen.simulation.compare import error_stats, first_difference
from codegen.simulation.harness import Loop, build_harness, prepare_loop

from arms import prismatic_dict, six_dof_dict, to_toml
from tools import REPO, require_matiec, require_tools

pytestmark = pytest.mark.filterwarnings("ignore:.*triangle inequality")

TRIALS = 1000                  # random inputs per block
LREAL_TOL = 0                  # LREAL blocks vs double C: bit for bit
TANH_TOL = 1e-13               # the ST tanh helper vs C's tanh, relative to the output's scale
SCHEMA = REPO / "third_party" / "plcopen" / "tc6_xml_v201.xsd"
ARMS = {"puma3": None, "cartesian4": prismatic_dict, "six": six_dof_dict,
        # every coefficient a runtime input p of the blocks (fluid, drive, density, controller)
        "cartesian4_p": lambda: {**prismatic_dict(), "parameters": {"runtime": ["fluid", "drive", "density",
                                                                                "controller"]}}}


def _setup(name, tmp_path):
    if ARMS[name] is None:
        return codegen.default_setup()
    path = tmp_path / f"{name}.toml"
    path.write_text(to_toml(ARMS[name]()))
    return load_setup(path)


@pytest.mark.parametrize("arm,precision", [("puma3", "double"), ("puma3", "float"), ("cartesian4", "double"),
                                           ("six", "double"), ("cartesian4_p", "double")])
def test_every_block_matches_the_c(arm, precision, tmp_path):
    require_tools("gcc")
    matiec = require_matiec()
    setup = _setup(arm, tmp_path)
    build = compile_st(setup, tmp_path / "plc", precision, matiec=matiec)
    result = compare_blocks(build, tmp_path, TRIALS)
    expected = {e.function.name() for e in all_exports(setup) if not e.simulation_only}
    assert set(result) == expected, f"blocks compared {sorted(result)} != exported {sorted(expected)}"
    print(f"{arm} {precision}: " + ", ".join(f"{k.split('_', 1)[1]} {v['agree']}/{v['trials']}" for k, v in result.items()))
    for name, r in result.items():
        assert r["trials"] == TRIALS
        what = "bit-identical" if precision == "double" else "within 1e-5 of the output's scale"
        assert r["agree"] == TRIALS, (f"{name} ({precision}): only {r['agree']} of {TRIALS} random inputs "
                                      f"{what} (worst relative {r['worst_relative']:.2e})")
        if precision == "double":
            assert r["worst_relative"] == LREAL_TOL


def test_cli_writes_st_and_plcopen_xml(tmp_path):
    out = tmp_path / "plc"
    proc = subprocess.run([sys.executable, "-m", "codegen", "generate", "--target", "st", "--out", str(out)],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in out.iterdir()) == [".uwcodegen-manifest", "puma3.st", "puma3.xml"]
    text = (out / "puma3.st").read_text()
    declarations = {line.split()[0] for line in text.splitlines() if line and line[0].isupper()
                    and line.split()[0] in ("FUNCTION", "FUNCTION_BLOCK", "TYPE", "PROGRAM", "CONFIGURATION")}
    assert declarations <= {"FUNCTION", "FUNCTION_BLOCK", "TYPE"}, declarations
    assert "FUNCTION_BLOCK puma3_controller\n" in text and "FUNCTION_BLOCK puma3_plant_step" not in text
    committed = REPO / "generated" / "puma3_st"
    assert (out / "puma3.st").read_text() == (committed / "puma3.st").read_text(), "generated/puma3_st is stale"


@pytest.mark.parametrize("precision", ["double", "float"])
def test_committed_st_is_current(precision):
    setup = codegen.default_setup()
    files = render_st(setup, all_exports(setup), precision)
    folder = REPO / "generated" / ("puma3_st" if precision == "double" else "puma3_st_float")
    for name, text in files.items():
        assert (folder / name).read_text() == text, (f"{folder.name}/{name} is stale: run python -m codegen "
                                                     f"generate --target st --precision {precision}")


def test_plcopen_xml_validates_against_the_schema():
    lxml = pytest.importorskip("lxml.etree")
    if not SCHEMA.exists():
        pytest.skip(f"the PLCopen schema is not at {SCHEMA}")
    schema = lxml.XMLSchema(lxml.parse(str(SCHEMA)))
    for folder in ("puma3_st", "puma3_st_float"):
        doc = lxml.parse(str(REPO / "generated" / folder / "puma3.xml"))
        assert schema.validate(doc), f"{folder}/puma3.xml: {schema.error_log}"
        pous = doc.findall(".//{http://www.plcopen.org/xml/tc6_0201}pou")
        assert {p.get("name") for p in pous} >= {"puma3_controller", "puma3_controller_step", "puma3_rnea"}


def test_blark_parses_the_controller_and_the_small_blocks():
    parse = pytest.importorskip("blark.parse")
    text = (REPO / "generated" / "puma3_st" / "puma3.st").read_text()
    for block in ("puma3_controller", "puma3_pid", "puma3_sacd_voltage", "puma3_observer_step"):
        start = text.index(f"FUNCTION_BLOCK {block}\n")
        source = text[start:text.index("END_FUNCTION_BLOCK", start) + len("END_FUNCTION_BLOCK")]
        result = parse.parse_source_code(source)
        assert result.exception is None, f"blark cannot parse {block}: {result.exception}"
    broken = parse.parse_source_code("FUNCTION_BLOCK x\nVAR_INPUT a : LREAL; END_VAR\na := ;\nEND_FUNCTION_BLOCK")
    assert broken.exception is not None, "control: blark must refuse broken ST"


def test_closed_loop_with_the_st_controller_reproduces_the_c_run(tmp_path):
    """The default scenario, every run, with puma3_controller (ST, LREAL, matiec) in the harness."""
    require_tools("cmake", "gcc")
    matiec = require_matiec()
    setup = codegen.default_setup()
    c_loop = prepare_loop(setup, tmp_path / "c")
    build = compile_st(setup, tmp_path / "plc", "double", matiec=matiec)
    exe = build_harness(build.c_dir, setup.arm.name, tmp_path / "st_build",
                        st_shim=controller_shim(build, tmp_path), st_includes=(matiec.lib / "C", build.iec_dir))
    st_loop = Loop(setup, tmp_path / "st", exe, c_loop.ref_csv, c_loop.ref, c_loop.x0)
    st_loop.folder.mkdir()
    columns = ["t"] + [f"c{i}" for i in range(1 + 6 * setup.arm.n + 3)]
    for run in RUNS:
        c_log, st_log = c_loop.run_c(run, run.name), st_loop.run_c(run, run.name)
        c_stats, st_stats = error_stats(c_log, setup.scenario.settle), error_stats(st_log, setup.scenario.settle)
        print(f"{run.name}: C max {c_stats['max_mm']:.4f} median {c_stats['median_mm']:.4f} mm; "
              f"ST max {st_stats['max_mm']:.4f} median {st_stats['median_mm']:.4f} mm")
        diff = first_difference(c_log, st_log, columns[:c_log.shape[1]], 0.0)
        assert diff is None, f"{run.name}: the ST closed loop departs from the C one at step {diff[0]} ({diff[2]:.3e})"


def test_reserved_port_names_get_one_documented_rename():
    assert st_name("integral") == "integral_io" and st_name("dt") == "dt_io" and st_name("q") == "q"
    assert {"INTEGRAL", "DT", "TIME", "SEL", "STEP"} <= RESERVED
    text = (REPO / "generated" / "puma3_st" / "puma3.st").read_text()
    assert "integral_io : ARRAY[0..2] OF LREAL" in text and "\n  integral :" not in text
    assert "Port renamed because IEC 61131-3 reserves its name: integral -> integral_io." in text
    # a port named like a standard type or block is renamed too, and the body uses the new name
    x, dt = ca.SX.sym("x"), ca.SX.sym("dt")
    f = ca.Function("step", [x, dt], [x * dt], ["x", "dt"], ["TON"])
    fb = st_function_block(kernel(f), {}, "demo")
    assert [p["name"] for p in fb["inputs"] + fb["outputs"]] == ["x", "dt_io", "TON_io"]
    assert any("dt_io[0]" in line for line in fb["body"]) and any(line.startswith("TON_io[0] :=") for line in fb["body"])


def test_unknown_operation_and_unwritable_constant_are_refused_by_name():
    x = ca.SX.sym("x")
    with pytest.raises(UnsupportedOperation, match=r"tan_user: CasADi operation OP_TAN"):
        kernel(ca.Function("tan_user", [x], [ca.tan(x)]))
    with pytest.raises(UnsupportedOperation, match="no IEC 61131-3 literal"):
        st_literal(float("inf"))
    assert st_literal(1e-05) == "1.0E-05" and st_literal(0.5) == "0.5" and st_literal(-2.0) == "-2.0"


def test_operation_coverage_against_c(tmp_path):
    """Every operation the IR knows in one block, compared with its C on random inputs and on ties,
    signed zeros, NaN and +-inf (where fmax/fmin/sign/comparisons of C and IEC could differ): bit for
    bit, NaN in the same places (a NaN's sign bit is not compared: IEC's ABS keeps it, fabs clears it)."""
    require_tools("gcc")
    matiec = require_matiec()
    a, b = ca.SX.sym("a", 4), ca.SX.sym("b", 4)
    outs = [a + b, a - b, a * b, a / (b * b + 1), -a, a * a, 2 * a, ca.sqrt(ca.fabs(a)), ca.sin(a), ca.cos(a),
            ca.fabs(a), ca.sign(a), ca.fmax(a, b), ca.fmin(a, b), a < b, a <= b, a == b, a != b,
            ca.logic_not(a), ca.logic_and(a, b), ca.logic_or(a, b), ca.if_else(a > 0, b, 0),
            ca.log(ca.fabs(a) + 0.5), 1 / (b * b + 1), ca.exp(-a * a)]
    f = ca.Function("puma3_coverage", [a, b], [ca.vertcat(*outs)], ["a", "b"], ["y"], {"cse": True})
    export = Export(f, "operation coverage", (Port("a", "-", ""), Port("b", "-", "")), (Port("y", "-", ""),))
    assert kernel(f).codes() - {"input", "output", "const"} >= {"add", "sub", "mul", "div", "neg", "sq", "twice",
                                                                 "sqrt", "sin", "cos", "fabs", "sign", "fmax", "fmin",
                                                                 "lt", "le", "eq", "ne", "not", "and", "or",
                                                                 "if_else_zero", "log", "inv", "exp"}
    build = compile_st(codegen.default_setup(), tmp_path / "plc", "double", exports=[export], matiec=matiec)
    result = compare_blocks(build, tmp_path, 20000, nonfinite=True)
    assert result["puma3_coverage"]["agree"] == 20000, result


def test_tanh_helper_has_the_same_values_as_c(tmp_path):
    """IEC has no tanh: the helper (series near 0, EXP elsewhere) against C's tanh, |x| up to 2 and
    beyond overflow of EXP(2x)."""
    require_tools("gcc")
    matiec = require_matiec()
    x = ca.SX.sym("x", 4)
    f = ca.Function("puma3_tanh_check", [x], [ca.vertcat(ca.tanh(x), ca.tanh(1e-3 * x), ca.tanh(400 * x))],
                    ["x"], ["y"])
    export = Export(f, "tanh", (Port("x", "-", ""),), (Port("y", "-", ""),))
    build = compile_st(codegen.default_setup(), tmp_path / "plc", "double", exports=[export], matiec=matiec)
    assert "FUNCTION puma3_tanh : LREAL" in (build.st_dir / "puma3.st").read_text()
    result = compare_blocks(build, tmp_path, 20000, tolerance=TANH_TOL)
    print(f"tanh helper: worst relative difference {result['puma3_tanh_check']['worst_relative']:.1e}")
    assert result["puma3_tanh_check"]["agree"] == 20000, result
