"""The package installs like any other: a wheel built from a clean copy of the checkout, installed
into a fresh virtual environment, generates C and answers --version from an unrelated folder."""
import os
import subprocess
import sys
import zipfile

import pytest

import codegen

from tools import REPO, clean_copy


def _run(cmd, **kw):
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    assert proc.returncode == 0, f"{' '.join(map(str, cmd))} failed:\n{proc.stdout}\n{proc.stderr}"
    return proc


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(venv python, console script) of a fresh venv with the wheel installed."""
    root = tmp_path_factory.mktemp("wheel")
    src = clean_copy(root / "src")
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", root / "dist", src])
    wheel = next((root / "dist").glob("uwcodegen-*.whl"))
    venv = root / "venv"
    _run([sys.executable, "-m", "venv", venv])
    python, script = venv / "bin" / "python", venv / "bin" / "uwcodegen"
    # dependencies from the index (or pip's cache), the package from the wheel only
    _run([python, "-m", "pip", "install", "-q", "--disable-pip-version-check", wheel],
         env={**os.environ, "PIP_NO_INPUT": "1"})
    return wheel, python, script


def test_wheel_carries_templates_c_sources_and_default_arm(installed):
    names = set(zipfile.ZipFile(installed[0]).namelist())
    for needed in ("codegen/templates/model.in.h", "codegen/templates/model.in.c", "codegen/c_harness/harness.c",
                   "codegen/c_harness/CMakeLists.txt", "codegen/firmware/m4f/main.c", "codegen/bench/bench_model.c",
                   "codegen/description/arms/puma3.toml", "codegen/c_harness/library.c", "codegen/c_harness/loop.c",
                   "codegen/campaign/engine.py"):
        assert needed in names, f"the wheel lacks {needed}"
    # the test-only third-party tools (matiec is GPL-3.0) stay out of what is distributed
    carried = [n for n in names if "third_party" in n or "matiec" in n.lower() or n.endswith((".xsd", ".tar.gz"))]
    assert not carried, f"the wheel carries test-only third-party files: {carried}"


def test_installed_package_generates_from_any_folder(installed, tmp_path):
    _, python, _ = installed
    where = _run([python, "-c", "import codegen; print(codegen.__file__)"], cwd=tmp_path).stdout.strip()
    assert str(tmp_path.parent) not in where or "venv" in where, where
    assert str(REPO) not in where, f"the venv imports the checkout, not the wheel: {where}"
    out = tmp_path / "X"
    _run([python, "-m", "codegen", "generate", "--out", out], cwd=tmp_path)
    assert sorted(p.name for p in out.iterdir()) == [".uwcodegen-manifest", "CMakeLists.txt", "puma3.c", "puma3.h", "puma3_sim.c"]
    committed = REPO / "generated" / "puma3"
    assert sorted(p.name for p in committed.iterdir()) == sorted(p.name for p in out.iterdir())
    for name in sorted(p.name for p in out.iterdir()):          # every file, not the header alone
        assert (out / name).read_bytes() == (committed / name).read_bytes(), \
            f"{name}: the wheel generates other bytes than the checkout's generated/puma3/{name}"


def test_console_script_version_and_help(installed, tmp_path):
    _, _, script = installed
    version = _run([script, "--version"], cwd=tmp_path).stdout.strip()
    assert version == f"uwcodegen {codegen.__version__}", version
    usage = _run([script, "--help"], cwd=tmp_path).stdout
    assert usage.startswith("usage: uwcodegen"), usage.splitlines()[0]
    assert "``" not in usage, "help shows raw reST markup"
    assert "python -m codegen" in _run([installed[1], "-m", "codegen", "--help"], cwd=tmp_path).stdout


def test_the_base_install_generates_and_campaign_names_its_extra(installed, tmp_path):
    """``pip install uwcodegen`` without extras: none of the extras' modules comes along, generate
    works (test above), and campaign says what to install, exit 2, nothing written."""
    _, python, script = installed
    found = _run([python, "-c", "import importlib.util as u; print([m for m in ('yourdfpy', 'trimesh', "
                  "'distributed', 'pyarrow', 'rich', 'optuna', 'matplotlib') if u.find_spec(m)])"], cwd=tmp_path)
    assert found.stdout.strip() == "[]", f"the base install pulled extras: {found.stdout}"
    out = tmp_path / "c"
    proc = subprocess.run([str(script), "campaign", "--spec", str(REPO / "examples/campaigns/puma3_robustness.toml"),
                           "--out", str(out)], cwd=tmp_path, capture_output=True, text=True)
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert proc.stderr.strip() == 'error: campaign needs the campaign extra: pip install "uwcodegen[campaign]"', proc.stderr
    assert not out.exists()
