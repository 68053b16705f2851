"""``python -m codegen bench``: timing, op counts and scaling, written to results/bench.json.

Every comparison is a ratio of figures measured in the same run (the machine is shared and
noisy); every time is a median over repeated timed loops. C is built with gcc -O2.

Op-count references (multiplications, additions for an n-joint serial arm, general links):
  Luh, Walker, Paul (1980), recursive Newton-Euler: 150n - 48, 131n - 48;
  Balafoutis, Patel, Misra (1988), the most efficient general recursive Newton-Euler:
  93n - 69, 81n - 66 (as tabulated by Featherstone & Orin, "Robot dynamics: equations and
  algorithms", ICRA 2000).
"""
from __future__ import annotations

import json
import math
import re
import platform
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from datetime import date
from pathlib import Path

import casadi as ca
import jinja2
import numpy as np

from .arm import Arm, arm_from_dict, without_fluid
from .catalog import all_exports
from .cli import REPO
from .dynamics import forward_dynamics, inverse_dynamics, mass_matrix
from .drives import controller_step
from .export import TEMPLATES, render, write
from .harness_io import scenario_text, write_reference
from .opcount import op_counts
from .rnea import rnea
from .run import build_harness, run_harness
from .simulate import RUNS, LoopFunctions, initial_plant_state, simulate
from .trajectory import reference

C_FLAGS = "-O2 -std=c99"
TIMED = ("rnea", "mass_matrix", "forward_dynamics", "controller_step")


def lwp_ops(n: int) -> int:
    return (150 * n - 48) + (131 * n - 48)


def balafoutis_ops(n: int) -> int:
    return (93 * n - 69) + (81 * n - 66)


def chain_arm(n: int, slices: int) -> Arm:
    """A generic n-joint revolute chain in water (modified DH, alternating twists), for scaling."""
    twists = (0.0, math.pi / 2, 0.0, -math.pi / 2)
    links = []
    for i in range(n):
        links.append(dict(joint="revolute", alpha=twists[i % 4] if i else 0.0, a=0.3 if i % 2 else 0.05,
                          d=0.1 * (i % 3), theta=0.1 * i, mass=5.0 - 0.5 * i, com=[0.15, 0.01 * i, 0.02],
                          inertia=[0.05, 0.04 + 0.002 * i, 0.03], radius=0.05, length=0.3, axis=[1, 0, 0]))
    return arm_from_dict(dict(name=f"chain{n}", convention="modified", slices=slices, link=links), "<chain>")


def fixed_base_rnea(arm: Arm) -> ca.Function:
    """tau(q, qd, qdd) with the base at rest (what the op-count formulas assume)."""
    q, qd, qdd = (ca.SX.sym(s, arm.n) for s in ("q", "qd", "qdd"))
    return ca.Function("fixed_rnea", [q, qd, qdd], [rnea(arm, q, qd, qdd)], {"cse": True})


def _machine() -> dict:
    model = next((l.split(":", 1)[1].strip() for l in Path("/proc/cpuinfo").read_text().splitlines()
                  if l.startswith("model name")), platform.processor()) if Path("/proc/cpuinfo").exists() else ""
    gcc = subprocess.run(["gcc", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    return {"cpu": model, "cores": __import__("os").cpu_count(), "python": sys.version.split()[0],
            "casadi": ca.__version__, "compiler": gcc, "c_flags": C_FLAGS, "date": date.today().isoformat()}


def _median_ns(fn, repeats: int, min_seconds: float = 0.01) -> float:
    calls = 1
    while True:
        t0 = time.perf_counter_ns()
        for _ in range(calls):
            fn()
        if time.perf_counter_ns() - t0 > min_seconds * 1e9 or calls > 1 << 20:
            break
        calls *= 2
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        for _ in range(calls):
            fn()
        samples.append((time.perf_counter_ns() - t0) / calls)
    return float(np.median(samples))


def _build(cmake_dir: Path, build: Path, defs: dict) -> None:
    for cmd in (["cmake", "-S", str(cmake_dir), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release",
                 *[f"-D{k}={v}" for k, v in defs.items()]], ["cmake", "--build", str(build)]):
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed:\n{proc.stdout}\n{proc.stderr}")


def c_call_times(arm: Arm, precision: str, tmp: Path, repeats: int) -> dict[str, float]:
    model = tmp / f"model_{arm.name}_{precision}"
    write(render(arm, all_exports(arm), precision), model)
    build = tmp / f"bench_{arm.name}_{precision}"
    _build(REPO / "bench", build, {"MODEL_DIR": model.resolve(), "MODEL_NAME": arm.name})
    out = subprocess.run([str(build / "bench_model"), str(repeats)], capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def python_call_times(arm: Arm, repeats: int) -> dict[str, dict[str, float]]:
    """The same CasADi functions called from Python: plain call and the buffer API."""
    from .simulate import Buffered
    fns = {"rnea": inverse_dynamics(arm), "mass_matrix": mass_matrix(arm),
           "forward_dynamics": forward_dynamics(arm), "controller_step": controller_step(arm)}
    rng = np.random.default_rng(1)
    result = {}
    for name, f in fns.items():
        args = [rng.uniform(-1, 1, f.nnz_in(i)) for i in range(f.n_in())]
        buffered = Buffered(f)
        result[name] = {"call_ns": _median_ns(lambda: f(*args), repeats),
                        "buffer_ns": _median_ns(lambda: buffered(*args), repeats)}
    return result


def pinocchio_times(arm: Arm, repeats: int) -> dict | None:
    """Pinocchio's rnea / crba / aba from Python on the rigid arm, and the Python overhead of a
    trivial Pinocchio call (so that the ratio can be read both ways)."""
    try:
        import pinocchio as pin
    except ImportError:
        return None
    model = pin.Model()
    model.gravity = pin.Motion(np.array(arm.gravity), np.zeros(3))
    parent = 0
    for i, link in enumerate(arm.links):
        rot = pin.utils.rotate("x", link.alpha) @ pin.utils.rotate("z", link.theta)
        placement = pin.SE3(rot, np.array([link.a, -math.sin(link.alpha) * link.d, math.cos(link.alpha) * link.d]))
        joint = pin.JointModelRZ() if link.joint == "revolute" else pin.JointModelPZ()
        parent = model.addJoint(parent, joint, placement, f"j{i}")
        model.appendBodyToJoint(parent, pin.Inertia(link.mass, np.array(link.com), np.array(link.inertia)),
                                pin.SE3.Identity())
    data = model.createData()
    q, v, a, tau = (np.random.default_rng(k).uniform(-1, 1, arm.n) for k in range(4))
    return {"rnea_ns": _median_ns(lambda: pin.rnea(model, data, q, v, a), repeats),
            "crba_ns": _median_ns(lambda: pin.crba(model, data, q), repeats),
            "aba_ns": _median_ns(lambda: pin.aba(model, data, q, v, tau), repeats),
            "python_overhead_ns": _median_ns(lambda: data.oMi, repeats),
            "called_from": "Python only (the C++ build needs the pin wheel's headers, Debian's Eigen and "
                           "g++); read the ratios with the measured Python overhead of a trivial attribute access"}


PIN_DEFINES = ["-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
               "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12"]
EIGEN = Path("/usr/include/eigen3")


def _pin_model_header(arm: Arm) -> str:
    """The rigid arm as C++ arrays for bench/bench_pinocchio.cpp (modified DH joint placements)."""
    def rows(values):
        return ",\n".join("  {" + ", ".join(repr(float(x)) for x in v) + "}" for v in values)
    rots, trans = [], []
    for link in arm.links:
        ca_, sa = math.cos(link.alpha), math.sin(link.alpha)
        ct, st = math.cos(link.theta), math.sin(link.theta)
        rots.append(np.array([[ct, -st, 0], [ca_ * st, ca_ * ct, -sa], [sa * st, sa * ct, ca_]]).ravel())
        trans.append([link.a, -sa * link.d, ca_ * link.d])
    return "\n".join([
        "// generated by python -m codegen bench", f"static const int N_JOINTS = {arm.n};",
        "static const int JOINT_TYPE[] = {" + ", ".join("0" if l.joint == "revolute" else "1" for l in arm.links) + "};",
        f"static const double GRAVITY[3] = {{{', '.join(repr(g) for g in arm.gravity)}}};",
        f"static const double PLACEMENT_R[][9] = {{\n{rows(rots)}\n}};",
        f"static const double PLACEMENT_P[][3] = {{\n{rows(trans)}\n}};",
        "static const double MASS[] = {" + ", ".join(repr(l.mass) for l in arm.links) + "};",
        f"static const double COM[][3] = {{\n{rows(l.com for l in arm.links)}\n}};",
        f"static const double INERTIA[][9] = {{\n{rows(np.array(l.inertia).ravel() for l in arm.links)}\n}};", ""])


def pinocchio_cpp_times(arm: Arm, tmp: Path, repeats: int) -> dict | None:
    """Pinocchio's rnea / crba / aba from C++, built against the pin wheel's headers (None when
    the wheel, Eigen or g++ is missing: then only the Python figures are reported)."""
    import shutil
    try:
        import cmeel
        prefix = Path(cmeel.__path__[0]).parent / "cmeel.prefix"
    except ImportError:
        return None
    if not ((prefix / "include" / "pinocchio").exists() and EIGEN.exists() and shutil.which("g++")):
        return None
    folder = tmp / "pin_cpp"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "pin_model.hpp").write_text(_pin_model_header(arm))
    exe = folder / "bench_pinocchio"
    subprocess.run(["g++", "-O2", "-std=c++17", "-DNDEBUG", *PIN_DEFINES, f"-I{prefix / 'include'}", f"-I{EIGEN}",
                    f"-I{folder}", str(REPO / "bench" / "bench_pinocchio.cpp"), "-o", str(exe)],
                   check=True, capture_output=True)
    out = subprocess.run([str(exe), str(repeats)], capture_output=True, text=True, check=True).stdout
    return json.loads(out)


def op_count_table(arms: list[Arm]) -> list[dict]:
    rows = []
    for arm in arms:
        rigid = without_fluid(arm)
        c = op_counts(fixed_base_rnea(rigid))
        flops = c["add"] + c["mul"] + c["div"]
        rows.append({"arm": arm.name, "n": arm.n, "rigid_flops": flops, "rigid_ops": c,
                     "underwater_ops": op_counts(fixed_base_rnea(arm)),
                     "luh_walker_paul": lwp_ops(arm.n), "balafoutis": balafoutis_ops(arm.n),
                     "ratio_to_balafoutis": flops / balafoutis_ops(arm.n)})
    return rows


def closed_loop_speed(arm: Arm, tmp: Path) -> dict:
    model = tmp / "loop_model"
    write(render(arm, all_exports(arm)), model)
    exe = build_harness(model.resolve(), arm.name, tmp / "loop_build")
    ref = reference(arm)
    write_reference(tmp / "ref.csv", arm, ref)
    scen = tmp / "loop.scenario"
    scen.write_text(scenario_text(arm, RUNS[3], initial_plant_state(arm, ref)) + "log_every = 100\n")
    sim_seconds = ref.t[-1] + arm.controller.control_period
    loops, totals = [], []
    for _ in range(5):
        printed = run_harness(exe, tmp / "ref.csv", scen, tmp / "loop.csv")
        loop, total = map(float, re.search(r"loop ([\d.]+) s, total ([\d.]+) s", printed).groups())
        loops.append(loop)
        totals.append(total)
    fns = LoopFunctions.of(arm)
    t0 = time.perf_counter()
    simulate(arm, ref, RUNS[3], fns)
    py = time.perf_counter() - t0
    c, c_total = float(np.median(loops)), float(np.median(totals))
    return {"simulated_s": sim_seconds, "control_rate_hz": 1 / arm.controller.control_period,
            "c_loop_s": c, "c_total_s": c_total, "python_loop_s": py, "c_real_time_factor": sim_seconds / c,
            "c_real_time_factor_with_io": sim_seconds / c_total,
            "python_real_time_factor": sim_seconds / py, "c_over_python": py / c,
            "note": "the C loop excludes reading the reference CSV (done before the loop, in total); "
                    "it logs every 100th period; the Python loop logs every period"}


def generation_time(arm: Arm, tmp: Path) -> dict:
    t0 = time.perf_counter()
    files = render(arm, all_exports(arm))
    gen = time.perf_counter() - t0
    folder = tmp / f"gen_{arm.name}"
    write(files, folder)
    t0 = time.perf_counter()
    subprocess.run(["gcc", *C_FLAGS.split(), "-c", str(folder / f"{arm.name}_casadi.c"), "-o", str(folder / "m.o")],
                   check=True)
    return {"arm": arm.name, "n": arm.n, "slices": arm.slices, "generate_s": gen,
            "compile_s": time.perf_counter() - t0, "c_bytes": len(files[f"{arm.name}_casadi.c"])}


def scaling(tmp: Path, joints, slices, repeats: int) -> list[dict]:
    entries, functions = [], []
    for n in joints:
        for s in slices:
            arm = chain_arm(n, s)
            f = inverse_dynamics(arm)
            name = f"scal_n{n}_s{s}"
            functions.append(ca.Function(name, f.sx_in(), f.call(f.sx_in()), f.name_in(), f.name_out(),
                                         {"cse": True}))
            entries.append({"name": name, "n": n, "slices": s, "ops": op_counts(functions[-1])["total"]})
    cg = ca.CodeGenerator("scaling_casadi.c", {"with_header": True})
    for f in functions:
        cg.add(f)
    folder = tmp / "scaling"
    folder.mkdir(parents=True, exist_ok=True)
    cg.generate(str(folder) + "/")
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATES), trim_blocks=True, lstrip_blocks=True)
    (folder / "bench_scaling.c").write_text(env.get_template("bench_scaling.in.c").render(entries=entries))
    exe = folder / "bench_scaling"
    subprocess.run(["gcc", *C_FLAGS.split(), "-D_POSIX_C_SOURCE=199309L", f"-I{REPO / 'bench'}", "-o", str(exe),
                    str(folder / "bench_scaling.c"), str(folder / "scaling_casadi.c"), "-lm"], check=True)
    out = subprocess.run([str(exe), str(repeats)], capture_output=True, text=True, check=True).stdout
    times = {(r["n"], r["slices"]): r["ns"] for r in map(json.loads, out.splitlines())}
    for e in entries:
        e["ns"] = times[(e["n"], e["slices"])]
    return entries


def fit_growth(rows: list[dict], key: str) -> dict:
    """Least squares key ~ c0 + c1 n + c2 n N; R^2 says how linear in n N the growth is."""
    a = np.array([[1.0, r["n"], r["n"] * r["slices"]] for r in rows])
    y = np.array([r[key] for r in rows])
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    resid = y - a @ coef
    return {"c0": float(coef[0]), "per_joint": float(coef[1]), "per_joint_slice": float(coef[2]),
            "r2": float(1 - resid @ resid / ((y - y.mean()) @ (y - y.mean())))}


def plot_scaling(path: Path, rows: list[dict]) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for n in sorted({r["n"] for r in rows}):
        sub = [r for r in rows if r["n"] == n]
        x = [r["n"] * r["slices"] for r in sub]
        axes[0].plot(x, [r["ops"] for r in sub], "o-", ms=3, label=f"n = {n}")
        axes[1].plot(x, [r["ns"] for r in sub], "o-", ms=3, label=f"n = {n}")
    for ax, label in zip(axes, ("CasADi operations", "ns per call (C, -O2)")):
        ax.set_xlabel("n x N (joints x slices)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("underwater inverse dynamics: cost vs joints and drag slices")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_bench(arm: Arm, out: Path, quick: bool = False) -> dict:
    repeats = 5 if quick else 21
    joints = (1, 2, 3) if quick else tuple(range(1, 8))
    slices = (1, 10) if quick else (1, 2, 5, 10, 20, 40)
    started = time.monotonic()
    result = {"machine": _machine(), "arm": arm.name, "quick": quick}
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        rigid = replace(without_fluid(arm), name=f"{arm.name}_rigid")
        c = {"double": c_call_times(arm, "double", tmp, repeats), "float": c_call_times(arm, "float", tmp, repeats),
             "rigid_double": c_call_times(rigid, "double", tmp, repeats)}
        py = python_call_times(arm, repeats)
        result["per_call_ns"] = {"c": c, "casadi_python": py,
                                 "ratio_casadi_call_over_c": {k: py[k]["call_ns"] / c["double"][k] for k in TIMED},
                                 "ratio_casadi_buffer_over_c": {k: py[k]["buffer_ns"] / c["double"][k] for k in TIMED}}
        pin_t = pinocchio_times(rigid, repeats)
        if pin_t:
            pin_t["ratio_rnea_over_c"] = pin_t["rnea_ns"] / c["rigid_double"]["rnea"]
            pin_t["ratio_crba_over_c"] = pin_t["crba_ns"] / c["rigid_double"]["mass_matrix"]
            pin_t["ratio_aba_over_c"] = pin_t["aba_ns"] / c["rigid_double"]["forward_dynamics"]
        pin_cpp = pinocchio_cpp_times(rigid, tmp, repeats)
        if pin_cpp:
            pin_t = pin_t or {}
            pin_t["cpp_ns"] = pin_cpp
            pin_t["cpp_over_c"] = {k: pin_cpp[k] / c["rigid_double"][k] for k in pin_cpp}
            pin_t["called_from"] = "C++ (g++ -O2, the pin wheel's headers, Debian's Eigen) and Python"
        result["pinocchio"] = pin_t
        result["op_counts"] = op_count_table([arm, chain_arm(6, arm.slices)] + ([] if quick else [chain_arm(7, 1)]))
        result["closed_loop"] = closed_loop_speed(arm, tmp)
        result["generation"] = [generation_time(arm, tmp)] + ([] if quick else [generation_time(chain_arm(6, 20), tmp)])
        rows = scaling(tmp, joints, slices, max(3, repeats // 2))
        result["scaling"] = {"rows": rows, "ops_fit": fit_growth(rows, "ops"), "ns_fit": fit_growth(rows, "ns")}
    out.parent.mkdir(parents=True, exist_ok=True)
    plot_scaling(out.parent / ("scaling_quick.png" if quick else "scaling.png"), rows)
    result["seconds"] = round(time.monotonic() - started, 1)
    out.write_text(json.dumps(result, indent=2) + "\n")
    return result


def print_bench(r: dict) -> None:
    c, py = r["per_call_ns"]["c"], r["per_call_ns"]["casadi_python"]
    print(f"machine: {r['machine']['cpu']}, {r['machine']['compiler']}, {r['machine']['c_flags']}, {r['machine']['date']}")
    print(f"{'function':18s} {'C double':>9s} {'C float':>9s} {'CasADi py':>10s} {'buffer':>9s} {'py/C':>7s}")
    for k in TIMED:
        print(f"{k:18s} {c['double'][k]:9.1f} {c['float'][k]:9.1f} {py[k]['call_ns']:10.0f} {py[k]['buffer_ns']:9.0f} "
              f"{py[k]['call_ns'] / c['double'][k]:7.0f}")
    if r["pinocchio"]:
        p = r["pinocchio"]
        print(f"rigid: C rnea {c['rigid_double']['rnea']:.1f} ns, Pinocchio (Python) rnea {p['rnea_ns']:.0f} ns "
              f"(Python overhead ~{p['python_overhead_ns']:.0f} ns)")
        if "cpp_ns" in p:
            print("rigid, Pinocchio C++ / generated C: " + ", ".join(
                f"{k} {p['cpp_ns'][k]:.0f} ns / {c['rigid_double'][k]:.0f} ns" for k in p["cpp_ns"]))
    for row in r["op_counts"]:
        print(f"ops {row['arm']:10s} n={row['n']}: rigid {row['rigid_flops']} flops, LWP {row['luh_walker_paul']}, "
              f"Balafoutis {row['balafoutis']} (ratio {row['ratio_to_balafoutis']:.2f})")
    cl = r["closed_loop"]
    print(f"closed loop: C {cl['c_real_time_factor']:.0f}x real time ({cl['c_real_time_factor_with_io']:.0f}x with "
          f"reading the CSV), Python {cl['python_real_time_factor']:.1f}x, ratio {cl['c_over_python']:.0f}")
    for g in r["generation"]:
        print(f"generation {g['arm']} (n={g['n']}, N={g['slices']}): {g['generate_s']:.1f} s, compile {g['compile_s']:.1f} s")
    f = r["scaling"]["ops_fit"]
    print(f"scaling: ops ~ {f['c0']:.0f} + {f['per_joint']:.1f} n + {f['per_joint_slice']:.2f} n N (R^2 {f['r2']:.4f})")
