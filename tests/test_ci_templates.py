"""The CI templates of examples/ci/ and the pre-commit hook run as written: their shell commands (not
the CI service) in a firmware repository laid out as the templates name it, with uwcodegen installed
from a wheel of this checkout by the template's own install command (pip finds the wheel, the
dependencies are the running environment's). The README shows the CI step."""
import os
import shutil
import subprocess
import sys

import pytest

import codegen
from codegen.paths import DEFAULT_ARM

from tools import REPO, clean_copy

yaml = pytest.importorskip("yaml")

CI = REPO / "examples" / "ci"
TRAJECTORY = REPO / "examples" / "trajectories" / "puma3_line.toml"


@pytest.fixture(scope="module")
def venv(tmp_path_factory):
    """The environment of a venv holding this checkout's wheel (the dependencies: the running
    environment's), in which the templates' ``pip install "uwcodegen==VERSION"`` finds it (no index)."""
    root = tmp_path_factory.mktemp("templates")
    src = clean_copy(root / "src")
    dist = root / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", dist, src], check=True,
                   capture_output=True)
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", root / "venv"], check=True)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env = {**env, "PATH": f"{root / 'venv' / 'bin'}{os.pathsep}{env['PATH']}", "PIP_NO_INDEX": "1",
           "PIP_FIND_LINKS": str(dist), "PIP_DISABLE_PIP_VERSION_CHECK": "1", "PIP_NO_INPUT": "1"}
    # into the venv itself: an uwcodegen of the running environment (an editable checkout) would satisfy the pin
    subprocess.run(["python", "-m", "pip", "install", "-q", "--no-deps", next(dist.glob("uwcodegen-*.whl"))],
                   env=env, check=True, capture_output=True)
    where = subprocess.run(["python", "-c", "import codegen; print(codegen.__file__)"], env=env, cwd=root,
                           capture_output=True, text=True).stdout
    assert where.startswith(str(root / "venv")), f"the venv imports {where}, not the wheel"
    return env


def firmware_repo(root, paths) -> None:
    """A user's repository: the arm file (a copy of the built-in arm's), its trajectory and the
    folder generated from it, at the paths a template names."""
    (root / paths["ARM"]).parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(DEFAULT_ARM, root / paths["ARM"])
    if "TRAJECTORY" in paths:
        shutil.copy(TRAJECTORY, root / paths["TRAJECTORY"])
    proc = subprocess.run([sys.executable, "-m", "codegen", "generate", paths["ARM"], "--out", paths["GENERATED"]],
                          cwd=root, capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert proc.returncode == 0, proc.stderr


def run_commands(commands, cwd, env):
    for command in commands:
        proc = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", command], cwd=cwd, env=env,
                              capture_output=True, text=True)
        assert proc.returncode == 0, f"{command}\nexit {proc.returncode}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"


def check_xml_passed(path):
    junitparser = pytest.importorskip("junitparser")
    suite = next(iter(junitparser.JUnitXml.fromfile(str(path))))
    assert suite.failures == 0 and [c.name for c in suite] == ["stale", "numerics", "loop", "m4f", "st"]


def test_the_templates_pin_this_version():
    for name in ("github-actions.yml", "gitlab-ci.yml"):
        assert f'pip install "uwcodegen=={codegen.__version__}"' in (CI / name).read_text(), name
    assert f"rev: v{codegen.__version__}" in (CI / "pre-commit-config.yaml").read_text()


def test_github_actions_workflow_runs(tmp_path, venv):
    job = yaml.safe_load((CI / "github-actions.yml").read_text())["jobs"]["uwcodegen-check"]
    firmware_repo(tmp_path, job["env"])
    steps = [step["run"] for step in job["steps"] if "run" in step]
    assert any("codegen check" in s for s in steps) and all("uses" in s or "run" in s for s in job["steps"])
    run_commands(steps, tmp_path, {**venv, **job["env"]})
    check_xml_passed(tmp_path / "check.xml")


def test_gitlab_job_runs(tmp_path, venv):
    job = yaml.safe_load((CI / "gitlab-ci.yml").read_text())["uwcodegen-check"]
    firmware_repo(tmp_path, job["variables"])
    run_commands(job["before_script"] + job["script"], tmp_path, {**venv, **job["variables"]})
    check_xml_passed(tmp_path / "check.xml")
    assert set(job["artifacts"]["paths"]) == {"check.json", "check.xml"}


def test_pre_commit_hook_runs_and_fails_a_stale_folder(tmp_path, venv):
    """The hook's entry with the example configuration's args, as pre-commit calls it (no file names):
    green on the folder as generated, exit 1 once the arm file changes."""
    hooks = {h["id"]: h for h in yaml.safe_load((REPO / ".pre-commit-hooks.yaml").read_text())}
    config = yaml.safe_load((CI / "pre-commit-config.yaml").read_text())["repos"][0]["hooks"][0]
    hook = hooks[config["id"]]
    assert config["id"] == "uwcodegen-check" and hook["pass_filenames"] is False and hook["language"] == "python"
    args = config["args"]
    firmware_repo(tmp_path, {"ARM": args[0], "GENERATED": args[args.index("--generated") + 1]})
    command = hook["entry"].split() + hook["args"] + args
    assert subprocess.run(command, cwd=tmp_path, env=venv, capture_output=True, text=True).returncode == 0
    arm = tmp_path / args[0]
    arm.write_text(arm.read_text().replace("k_p = 10.0", "k_p = 11.0", 1))
    proc = subprocess.run(command, cwd=tmp_path, env=venv, capture_output=True, text=True)
    assert proc.returncode == 1 and "the arm file changed" in proc.stdout, proc.stdout + proc.stderr


def test_the_readme_shows_the_ci_step():
    readme = (REPO / "README.md").read_text()
    start = readme.index("```yaml\n- run: |")
    step = readme[start:readme.index("```\n", start + 8)].splitlines()[1:]
    assert len(step) == 3, step
    assert f'pip install "uwcodegen=={codegen.__version__}"' in step[1] and "codegen check" in step[2]
