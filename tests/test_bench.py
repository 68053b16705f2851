"""The benchmark command runs end to end on a reduced setting (so that it cannot rot).
It asserts only that every figure is there and positive: timings are not tests."""
import json
import subprocess
import sys

from tools import REPO, require_tools


def _positive_numbers(obj, path="bench"):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _positive_numbers(v, f"{path}.{k}")
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _positive_numbers(v, f"{path}[{i}]")
    elif isinstance(obj, (int, float)) and not isinstance(obj, bool):
        yield path, obj


def test_bench_quick(tmp_path):
    require_tools("cmake", "gcc")
    proc = subprocess.run([sys.executable, "-m", "codegen", "bench", "--quick", "--out", str(tmp_path)],
                          capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    r = json.loads((tmp_path / "bench.json").read_text())
    for section in ("per_call_ns", "pinocchio", "op_counts", "closed_loop", "generation", "scaling"):
        assert r[section], f"bench.json lacks {section}"
    for fn in ("rnea", "mass_matrix", "forward_dynamics", "controller_step"):
        for variant in ("double", "float", "rigid_double"):
            assert r["per_call_ns"]["c"][variant][fn] > 0
        assert r["per_call_ns"]["ratio_casadi_call_over_c"][fn] > 0
    skip = ("c0", "per_joint", "per_joint_slice", "r2")   # fitted coefficients may have either sign
    bad = [(p, v) for p, v in _positive_numbers(r) if v <= 0 and not p.endswith(skip)
           and ".rigid_ops." not in p and ".underwater_ops." not in p and not p.endswith("quick")]
    assert not bad, f"non-positive figures: {bad[:10]}"
    assert (tmp_path / "scaling.png").stat().st_size > 10_000
    stages = [l for l in proc.stdout.splitlines() if l.startswith("[")]
    assert len(stages) >= 5, f"bench should report its stages as it goes:\n{proc.stdout}"
