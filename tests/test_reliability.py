"""Reliability: fuzzed generated code, sanitized and valgrind-checked harness, bad CLI input,
deterministic generation."""
import os
import shutil
import subprocess
import sys
import time

import pytest

import codegen
from codegen.paths import DEFAULT_ARM
from codegen.simulation.closed_loop import RUNS, initial_plant_state
from codegen.simulation.harness import build_harness
from codegen.simulation.harness_io import write_reference, write_scenario
from codegen.simulation.trajectory import reference
from codegen.tools import run_checked

from tools import REPO, require_tools

pytestmark = pytest.mark.filterwarnings("ignore:.*triangle inequality")

# executions per CI run of each generated-code target (about 30 s each at ~100k/s here) and of each
# harness reader (~100k/s each); long run: fuzz/CMakeLists.txt. A run budget and a seed, not a time:
# the same inputs on every machine, so that a finding is reproduced by the command the failure prints
GENERATED_RUNS = int(os.environ.get("UW_FUZZ_RUNS", "3000000"))
READER_RUNS = int(os.environ.get("UW_FUZZ_READER_RUNS", "500000"))
FUZZ_SEED = 1
SANITIZE = "-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"
SHORT_REF = REPO / "c_harness" / "tests" / "short_reference.csv"
SHORT_SCENARIO = REPO / "c_harness" / "tests" / "short.scenario"


@pytest.fixture(scope="module")
def fuzzers(tmp_path_factory):
    require_tools("clang", "cmake")
    build = tmp_path_factory.mktemp("fuzz")
    run_checked(["cmake", "-S", REPO / "fuzz", "-B", build, "-DCMAKE_C_COMPILER=clang"], "configuring fuzz")
    run_checked(["cmake", "--build", build], "building fuzz")
    return build


def fuzz(fuzzers, target: str, runs: int, tmp_path, *options: str):
    """libFuzzer on a copy of fuzz/corpus/TARGET for ``runs`` executions from FUZZ_SEED, the corpus
    not reloaded from disk (a timer) and, where setarch can, address randomisation off (libFuzzer
    traces the operands of comparisons, pointers too): the same inputs every time. A finding names
    the command that repeats the run. Returns the corpus folder after the run."""
    corpus = tmp_path / "corpus"
    shutil.copytree(REPO / "fuzz" / "corpus" / target, corpus)
    norandom = ["setarch", "-R"] if shutil.which("setarch") else []
    command = [*norandom, str(fuzzers / f"fuzz_{target}"), f"-runs={runs}", f"-seed={FUZZ_SEED}", "-reload=0",
               "-timeout=5", *options, f"-artifact_prefix={tmp_path}/", str(corpus)]
    start = time.monotonic()
    proc = subprocess.run(command, capture_output=True, text=True)
    done = [l for l in proc.stderr.splitlines() if l.startswith("Done")]
    print(f"fuzz_{target}: {done[-1] if done else proc.stderr[-500:]} in {time.monotonic() - start:.0f} s")
    repeat = f"cp -r fuzz/corpus/{target} {corpus} && {' '.join(command)}"
    assert proc.returncode == 0, f"fuzz_{target} found a problem (repeat: {repeat}):\n{proc.stderr[-3000:]}"
    assert done and done[-1].startswith(f"Done {runs} runs"), proc.stderr[-2000:]
    return corpus


def test_a_fuzz_run_is_repeated_input_for_input(fuzzers, tmp_path):
    """Two runs of one budget and seed end on the same corpus (libFuzzer names each input by its
    SHA-1): what a run found, the same command finds again."""
    first, second = (sorted(p.name for p in fuzz(fuzzers, "rnea", 50000, tmp_path / k).iterdir()) for k in "ab")
    differ = sorted(set(first) ^ set(second))
    assert not differ, f"two runs of one seed differ in {len(differ)} of {len(first)} inputs, e.g. {differ[:3]}"


@pytest.mark.parametrize("target", ["rnea", "controller"])
def test_fuzz_generated_code(fuzzers, target, tmp_path):
    fuzz(fuzzers, target, GENERATED_RUNS, tmp_path)


@pytest.mark.parametrize("target", ["scenario", "reference"])
def test_fuzz_harness_readers(fuzzers, target, tmp_path):
    """The harness's scenario and reference readers on mutated inputs (fuzz/fuzz_{scenario,reference}.c):
    no crash or sanitizer finding, every refusal names the file, what is accepted is within bounds."""
    fuzz(fuzzers, target, READER_RUNS, tmp_path, f"-dict={REPO / 'fuzz' / (target + '.dict')}")


def _harness(build, flags=""):
    return build_harness(REPO / "generated" / "puma3", "puma3", build, flags=flags, build_type="Debug")


def test_sanitized_harness_runs_default_scenario_clean(tmp_path):
    require_tools("cmake", "gcc")
    exe = _harness(tmp_path / "asan", SANITIZE)
    setup = codegen.default_setup()
    ref = reference(setup)
    write_reference(tmp_path / "ref.csv", setup.arm, ref)
    write_scenario(tmp_path / "s.scenario", setup, RUNS[3], initial_plant_state(setup, ref))
    start = time.monotonic()
    proc = subprocess.run([str(exe), str(tmp_path / "ref.csv"), str(tmp_path / "s.scenario"), str(tmp_path / "o.csv")],
                          capture_output=True, text=True)
    print(f"ASan+UBSan harness, default scenario: {time.monotonic() - start:.1f} s")
    assert proc.returncode == 0 and "runtime error" not in proc.stderr and "ERROR" not in proc.stderr, proc.stderr


def test_harness_under_valgrind(tmp_path):
    require_tools("cmake", "valgrind")
    exe = _harness(tmp_path / "plain")
    start = time.monotonic()
    proc = subprocess.run(["valgrind", "-q", "--error-exitcode=1", "--leak-check=full", "--errors-for-leak-kinds=all",
                           str(exe), str(SHORT_REF), str(SHORT_SCENARIO), str(tmp_path / "o.csv")],
                          capture_output=True, text=True)
    print(f"valgrind harness, short scenario: {time.monotonic() - start:.1f} s")
    assert proc.returncode == 0, proc.stderr


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "codegen", *args], capture_output=True, text=True, cwd=cwd or REPO)


@pytest.mark.parametrize("args,fragment", [
    (("generate", "--precision", "quad"), "invalid choice: 'quad'"),
    (("generate", "no/such/arm.toml"), "no such arm file"),
    (("report", "--vectors", "0"), "expected a positive integer, got 0"),
    (("report", "--vectors", "many"), "expected a positive integer, got 'many'"),
    (("faults", "--only", "meteor"), "--only meteor: unknown fault case"),
    (("launch",), "invalid choice: 'launch'"),
])
def test_bad_cli_arguments(args, fragment):
    proc = _cli(*args)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert fragment in proc.stderr and "Traceback" not in proc.stderr, proc.stderr


def test_generate_into_a_file_is_refused(tmp_path):
    target = tmp_path / "afile"
    target.write_text("x")
    proc = _cli("generate", "--out", str(target))
    assert proc.returncode == 2 and "exists and is not a folder" in proc.stderr
    assert target.read_text() == "x"


def test_run_with_bad_arm_writes_nothing(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(DEFAULT_ARM.read_text().replace("slices = 10", "slices = 0"))
    results = tmp_path / "results"
    proc = _cli("run", str(bad), "--out", str(results))
    assert proc.returncode == 2 and "'slices'" in proc.stderr
    assert not results.exists()


def test_run_with_unreachable_path_is_refused_clearly(tmp_path):
    arm = tmp_path / "far.toml"
    arm.write_text(DEFAULT_ARM.read_text().replace("offset = 0.5 ", "offset = 5.0 "))
    proc = _cli("run", str(arm), "--out", str(tmp_path / "results"))
    assert proc.returncode == 2, proc.stderr
    assert "out of" in proc.stderr and "reach" in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    assert not (tmp_path / "results").exists(), "nothing is written for a refused run"


def test_header_records_generator_version_and_arm_hash():
    header = (REPO / "generated" / "puma3" / "puma3.h").read_text()
    assert f'PUMA3_ARM_SHA256 "{codegen.default_arm().sha256}"' in header
    assert f'PUMA3_GENERATOR_VERSION "{codegen.__version__}"' in header


def test_generating_twice_is_byte_identical(tmp_path):
    for out in ("a", "b"):
        assert _cli("generate", "--out", str(tmp_path / out)).returncode == 0
    for path in (tmp_path / "a").iterdir():
        assert path.read_bytes() == (tmp_path / "b" / path.name).read_bytes(), path.name
