"""``python -m codegen check`` as a user's CI runs it: a clean folder passes; a changed arm file, a
hand-edited constant, a missing file, another tool version, bad compiler flags each fail with exit 1
and say what to do; bad usage exits 2; the JUnit XML parses with a JUnit parser and agrees with the
JSON. And ``run`` exits 1 when the C harness and the Python reference differ."""
import functools
import json
import re
import shutil

import pytest

import codegen
from codegen import build
from codegen.commands.check import check_loop, check_m4f, check_stale, subject
from codegen.commands.cli import main
from codegen.export.record import FIELDS, MARK, read_record, record
from codegen.export.stale import compare_folders
from codegen.paths import C_HARNESS, DEFAULT_ARM
from codegen.progress import QUIET
from codegen.simulation import harness

from tools import REPO, require_matiec, require_tools

CLEAN = REPO / "generated" / "puma3"


def check(capsys, *args):
    """(exit status, stdout, stderr) of ``python -m codegen check ARGS``, in this process."""
    capsys.readouterr()
    status = main(["check", *map(str, args)])
    out, err = capsys.readouterr()
    return status, out, err


@pytest.fixture
def folder(tmp_path):
    """A copy of the committed generated folder of the built-in arm."""
    return shutil.copytree(CLEAN, tmp_path / "puma3")


def failure(out: str, name: str) -> str:
    """The FAIL block of a check in check's output (its details and what to do)."""
    match = re.search(rf"^FAIL {name}: .*?(?=^\S|\Z)", out, re.M | re.S)
    assert match, f"no failure of {name} in:\n{out}"
    return match.group(0)


# ---- fast: records, stale comparison, usage -------------------------------------------------------

def test_the_header_records_what_generated_it(tmp_path):
    assert main(["generate", "--precision", "float", "--out", str(tmp_path / "c")]) == 0
    assert main(["generate", "--target", "st", "--out", str(tmp_path / "st")]) == 0
    setup = codegen.default_setup()
    for sub, target, precision, header in (("c", "c", "float", "puma3.h"), ("st", "st", "double", "puma3.st")):
        path, rec = read_record(tmp_path / sub)
        assert path.name == header and set(rec) == set(FIELDS)
        assert rec == record(setup, target, precision)
        assert rec["sha256"] == setup.arm.sha256 and rec["arm"] == "puma3.toml"


def test_stale_names_the_file_and_the_first_differing_line(tmp_path, folder):
    text = (folder / "puma3.c").read_text().splitlines(keepends=True)
    text[99] = text[99].rstrip("\n") + " /* edited */\n"
    (folder / "puma3.c").write_text("".join(text))
    (folder / "puma3_sim.c").unlink()
    (folder / "notes.txt").write_text("the user's own file")
    found = {d.file: d for d in compare_folders(CLEAN, folder)}
    assert set(found) == {"puma3.c", "puma3_sim.c"}, "the user's file is not generation's business"
    assert found["puma3.c"].kind == "differs" and found["puma3.c"].line == 100
    assert "/* edited */" in found["puma3.c"].found and "/* edited */" not in found["puma3.c"].expected
    assert found["puma3_sim.c"].kind == "missing"


@pytest.mark.parametrize("key, value, says", [
    ("uwcodegen", "0.2.9", "uwcodegen version changed"), ("casadi", "3.6.0", "casadi version changed"),
    ("sha256", "0" * 64, "the arm file changed"), ("arm", "other_arm.toml", "another arm file")])
def test_a_record_that_differs_says_what_changed(tmp_path, folder, key, value, says):
    header = folder / "puma3.h"
    rec = read_record(folder)[1]
    header.write_text(header.read_text().replace(f'"{key}": "{rec[key]}"', f'"{key}": "{value}"', 1))
    arm_args = [str(DEFAULT_ARM)] if key == "arm" else []      # without ARM, another arm's folder is refused
    s = subject(codegen.default_setup(), folder, arm_args, None, None)
    result = check_stale(s, tmp_path, QUIET)
    assert result.status == "fail" and "puma3.h line 7 differs" in result.summary and says in result.summary
    assert f"regenerate with: python -m codegen generate {' '.join(arm_args + [''])}--out" in result.todo
    if key in ("uwcodegen", "casadi"):
        assert f"pip install uwcodegen=={rec['uwcodegen'] if key != 'uwcodegen' else value}" in result.todo


def test_an_expected_option_the_folder_lacks_fails_as_options(tmp_path, folder):
    s = subject(codegen.default_setup(), folder, [], None, "float")
    result = check_stale(s, tmp_path, QUIET)
    assert result.status == "fail" and "options changed (--precision)" in result.summary
    assert "--precision float --out" in result.todo


def test_bad_usage_exits_2_with_one_line(capsys, tmp_path, folder):
    other = tmp_path / "other"
    shutil.copytree(REPO / "generated" / "puma3", other)
    h = other / "puma3.h"
    h.write_text(h.read_text().replace('"arm": "puma3.toml"', '"arm": "my_arm.toml"', 1))
    (tmp_path / "report").mkdir()
    cases = [(["--generated", tmp_path / "nope"], "no such folder"),
             (["--generated", folder, "--trajectory", REPO / "examples/trajectories/puma3_line.toml"],
              "--trajectory: goes with --level full"),
             (["--generated", folder, "--stack-budget", "100"], "--stack-budget: goes with --level full"),
             (["--generated", folder, "--require", "st"], "--require st: the st check runs with --level full"),
             (["--generated", folder, "--junit", tmp_path / "report"], "--junit"),
             (["--generated", other], "generated from the arm file my_arm.toml; give it"),
             (["--generated", folder, "--level", "full", "--trajectory", tmp_path / "missing.toml"], "missing.toml")]
    for args, says in cases:
        status, out, err = check(capsys, *args)
        lines = err.strip().splitlines()
        assert status == 2 and len(lines) == 1 and says in lines[0] and "Traceback" not in err, (args, err)
        assert "check:" not in out, "nothing ran"


# ---- slow: the folder compiled and compared --------------------------------------------------------

def test_a_clean_folder_passes_and_the_junit_xml_parses(capsys, tmp_path, folder):
    junitparser = pytest.importorskip("junitparser")
    status, out, _ = check(capsys, "--generated", folder, "--junit", tmp_path / "r" / "check.xml",
                           "--json", tmp_path / "r" / "check.json")
    assert status == 0, out
    assert re.search(r"^stale\s+PASS", out, re.M) and re.search(r"^numerics\s+PASS .* bit for bit", out, re.M)
    report = json.loads((tmp_path / "r" / "check.json").read_text())
    assert report["passed"] and [c["check"] for c in report["checks"]] == ["stale", "numerics"]
    numerics = report["checks"][1]["data"]
    assert max(numerics["worst_ulps"].values()) == 0.0 and len(numerics["worst_ulps"]) == 17
    xml = junitparser.JUnitXml.fromfile(str(tmp_path / "r" / "check.xml"))
    suites = list(xml)
    assert len(suites) == 1 and suites[0].tests == 2 and suites[0].failures == 0 and suites[0].skipped == 0
    assert [case.name for case in suites[0]] == ["stale", "numerics"]
    assert all(case.is_passed for case in suites[0])


def test_a_hand_edited_constant_fails_stale_and_numerics(capsys, tmp_path, folder):
    junitparser = pytest.importorskip("junitparser")
    source = (folder / "puma3.c").read_text()
    m = re.search(r"= (0\.[0-9]{6,});", source)
    edited = m.group(1)[:-1] + str((int(m.group(1)[-1]) + 1) % 10)
    (folder / "puma3.c").write_text(source[:m.start(1)] + edited + source[m.end(1):])
    line = source[:m.start(1)].count("\n") + 1
    status, out, _ = check(capsys, "--generated", folder, "--junit", tmp_path / "check.xml")
    assert status == 1
    stale = failure(out, "stale")
    assert f"puma3.c line {line} differs: edited after generation" in stale and edited in stale
    assert "what to do: regenerate with: python -m codegen generate --out" in stale
    assert "keep changes out of generated files" in stale
    numerics = failure(out, "numerics")
    assert re.search(r"puma3_\w+ output \w+ at seeded input \d+ \(seed \d+\): \|C - CasADi\| = \S+", numerics)
    suite = next(iter(junitparser.JUnitXml.fromfile(str(tmp_path / "check.xml"))))
    assert suite.failures == 2
    results = {case.name: case.result for case in suite}
    assert isinstance(results["stale"][0], junitparser.Failure) and "edited after generation" in results["stale"][0].message


def test_a_missing_file_fails(capsys, folder):
    (folder / "puma3_sim.c").unlink()
    status, out, _ = check(capsys, "--generated", folder)
    assert status == 1
    stale = failure(out, "stale")
    assert "puma3_sim.c is missing: a generated file is missing" in stale and "not committed" in stale
    assert "puma3_plant_step: not in the folder's C" in failure(out, "numerics")


def test_a_changed_arm_file_fails_and_names_it(capsys, tmp_path):
    arm = tmp_path / "my_arm.toml"
    shutil.copy(DEFAULT_ARM, arm)
    assert main(["generate", str(arm), "--out", str(tmp_path / "gen")]) == 0
    arm.write_text(re.sub(r"(?m)^k_p = \S+", "k_p = 12.0", arm.read_text()))
    status, out, _ = check(capsys, arm, "--generated", tmp_path / "gen")
    assert status == 1
    stale = failure(out, "stale")
    assert "the arm file changed: the folder was generated from my_arm.toml (sha256" in stale
    assert "'  r5 = 10.0;'; generation writes '  r5 = 12.0;'" in stale
    assert f"regenerate with: python -m codegen generate {arm} --out {tmp_path / 'gen'}" in stale
    assert "puma3_controller_step" in failure(out, "numerics") or "puma3_pid" in failure(out, "numerics")


def test_the_users_compiler_flags_are_honoured(capsys, monkeypatch, tmp_path, folder):
    """CFLAGS replaces the project's flags: -ffast-math reorders the arithmetic and bit for bit is lost."""
    monkeypatch.setenv("CC", "gcc")
    monkeypatch.setenv("CFLAGS", "-O1 -ffast-math")
    status, out, _ = check(capsys, "--generated", folder, "--json", tmp_path / "check.json")
    numerics = json.loads((tmp_path / "check.json").read_text())["checks"][1]
    assert status == 1 and numerics["status"] == "fail", out
    assert numerics["data"]["compiler"][:3] == ["gcc", "-O1", "-ffast-math"]
    assert "allowed 0" in numerics["details"] and "unset CFLAGS" in numerics["todo"]
    tiny = float("5e-324")                 # the smallest subnormal, multiplied at run time below
    assert tiny * 1.5 > 0, "loading the -ffast-math library set flush-to-zero in the checker's process"


def test_a_float_folder_passes_within_the_ulp_bound(capsys, tmp_path):
    status, out, _ = check(capsys, "--generated", REPO / "generated" / "puma3_float", "--json", tmp_path / "c.json")
    assert status == 0, out
    numerics = json.loads((tmp_path / "c.json").read_text())["checks"][1]["data"]
    assert 0 < max(numerics["worst_ulps"].values()) <= numerics["bound_ulps"]


# ---- slow: the closed loop, run's exit status ------------------------------------------------------

@pytest.fixture
def differing_harness(tmp_path, monkeypatch):
    """The harness builds (codegen.build's and CMake's build_harness) use a copy of c_harness/ whose loop
    nudges the first voltage by 1e-12 relative each period: it runs, and its log departs from the Python
    reference."""
    copy = shutil.copytree(C_HARNESS, tmp_path / "harness")
    loop = copy / "loop.c"
    text = loop.read_text()
    anchor = "    memcpy(state, state_next, sizeof state);\n"
    assert anchor in text
    loop.write_text(text.replace(anchor, anchor + "    u[0] = u[0] * (real_t)(1.0 + 1e-12);\n", 1))
    monkeypatch.setattr(harness, "build_harness", functools.partial(harness.build_harness, harness=copy))
    monkeypatch.setattr(build, "C_HARNESS", copy)


def test_run_exits_1_when_c_and_python_differ(capsys, tmp_path, differing_harness):
    capsys.readouterr()
    status = main(["run", "--out", str(tmp_path / "out")])
    _, err = capsys.readouterr()
    assert status == 1
    assert "error: C and Python differ in pid, sacd, sacd_observer, extended_observer (first: t = " in err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert not any(r["bit_identical"] for r in summary["runs"].values())


def test_the_loop_check_fails_when_the_harness_departs(tmp_path, folder, differing_harness):
    s = subject(codegen.default_setup(), folder, [], None, None)
    result = check_loop(s, None, tmp_path, QUIET)
    assert result.status == "fail" and result.summary.startswith("C and Python differ in pid")
    assert re.search(r"pid: first at row \d+ \(t = \S+ s\), column u0, by \S+", result.details)


def test_full_level_passes_on_the_built_in_arm(capsys, tmp_path, folder):
    require_tools("cmake", "arm-none-eabi-gcc")
    require_matiec()
    status, out, _ = check(capsys, "--generated", folder, "--level", "full", "--require", "st", "--require", "m4f",
                           "--flash-budget", "1000000", "--stack-budget", "100000", "--json", tmp_path / "c.json")
    assert status == 0, out
    report = json.loads((tmp_path / "c.json").read_text())
    assert [(c["check"], c["status"]) for c in report["checks"]] == [
        ("stale", "pass"), ("numerics", "pass"), ("loop", "pass"), ("m4f", "pass"), ("st", "pass")]
    assert report["checks"][2]["data"]["differ"] == {}
    m4f = report["checks"][3]["data"]
    assert 0 < m4f["stack_bytes"] < m4f["flash_bytes"] and "puma3_controller_step" in m4f["stack_bytes_by_function"]


def test_an_m4f_budget_exceeded_fails_naming_it(tmp_path, folder):
    require_tools("arm-none-eabi-gcc")
    s = subject(codegen.default_setup(), folder, [], None, None)
    result = check_m4f(s, tmp_path, QUIET, set(), {"flash_bytes": 1000, "stack_bytes": None})
    assert result.status == "fail" and re.fullmatch(r"flash \d+ B > budget 1000 B", result.summary), result.summary


def test_without_matiec_st_is_skipped_or_fails_when_required(capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("UW_MATIEC", str(tmp_path / "no-matiec"))
    monkeypatch.setenv("PATH", "/usr/bin:/bin")
    st = REPO / "generated" / "puma3_st"
    status, out, _ = check(capsys, "--generated", st)
    assert status == 0 and re.search(r"^numerics\s+SKIP\s+\S+\s+skipped: matiec not found", out, re.M), out
    status, out, _ = check(capsys, "--generated", st, "--require", "st")
    assert status == 1 and "required (--require st)" in out


def test_an_st_folder_is_compared_through_matiec(capsys):
    require_matiec()
    status, out, _ = check(capsys, "--generated", REPO / "generated" / "puma3_st", "--require", "st")
    assert status == 0, out
    assert re.search(r"^numerics\s+PASS .* blocks x \d+ inputs: ST \(matiec\) == the generated C, bit for bit", out, re.M)


def test_record_line_is_inside_the_first_comment():
    for name in ("puma3/puma3.h", "puma3_st/puma3.st"):
        text = (REPO / "generated" / name).read_text()
        end = text.index("*/") if name.endswith(".h") else text.index("*)")
        assert 0 < text.index(MARK) < end, f"{name}: the record must be inside the header's first comment"
