"""The docs' measured tables, rendered from ``docs/figures/*.json`` so that words and figures cannot
drift apart.

A table sits in a Markdown file between ``<!-- table:NAME -->`` and ``<!-- /table -->``; ``render``
replaces what is between them with ``TABLES[NAME]`` of the JSON it reads. ``publish`` calls it after
copying new figures; a test checks that the committed docs equal what it renders from the committed
JSON. Nothing here imports another module of the package.
"""
from __future__ import annotations

import json
import re
from pathlib import Path

OPS = ("add", "mul", "div", "sqrt", "log", "trig", "compare")
RUNS = ("pid", "sacd", "sacd_observer", "extended_observer")
# what the paper reports for each run (Filaretov et al. 2020, fig. 5-7); not a measurement of ours
PAPER = {"pid": "≈ 32", "sacd": "≤ 15", "sacd_observer": '0.4 "over most of the trajectory"',
         "extended_observer": "—"}
MARKER = re.compile(r"(<!-- table:(?P<name>[a-z_]+) -->\n)(?P<body>.*?)(<!-- /table -->)", re.S)


def _row(cells) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _table(header, rows) -> str:
    lines = [_row(header), _row(["---"] * len(header))] + [_row(r) for r in rows]
    return "\n".join(lines) + "\n"


def _ops(ops: dict) -> str:
    return "/".join(str(ops[k]) for k in OPS)


def _load(figures: Path, name: str) -> dict:
    return json.loads((figures / name).read_text())


def results(figures: Path) -> str:
    """The four runs of the reference scenario (``summary.json``, written by ``run``)."""
    runs = _load(figures, "summary.json")["runs"]
    rows = [(runs[k]["label"], f"{runs[k]['max_mm']:.2f}", f"{runs[k]['median_mm']:.2f}",
             f"{runs[k]['c_vs_python_max_dq_rad']:g}", PAPER[k]) for k in RUNS]
    return _table(("run", "max, mm", "median, mm", "C vs Python max \\|Δq\\|, rad", "paper"), rows)


def per_call(figures: Path) -> str:
    """Per-call times of the generated C and of CasADi (``bench.json``, written by ``bench``)."""
    calls = _load(figures, "bench.json")["per_call_ns"]
    c, py = calls["c"], calls["casadi_python"]
    rows = []
    for fn in ("rnea", "mass_matrix", "forward_dynamics", "controller_step"):
        rows.append((f"`{fn}`", f"{c['double'][fn]:.0f}", f"{c['float'][fn]:.0f}",
                     f"{c['rigid_double'][fn]:.0f}", f"{py[fn]['call_ns'] / 1e3:.0f}",
                     f"{py[fn]['buffer_ns'] / 1e3:.1f}", f"{calls['ratio_casadi_call_over_c'][fn]:.0f}"))
    rows.append(("`controller_law` (P* from a table)", f"{c['double']['controller_law']:.0f}",
                 f"{c['float']['controller_law']:.0f}", "", "", "", ""))
    pair = {p: f"{c[p]['plant_step']:.0f} / {c[p]['plant_step_unloaded']:.0f}" for p in ("double", "float")}
    rows.append(("`plant_step` / `plant_step_unloaded` (rk3)", pair["double"], pair["float"], "", "", "", ""))
    return _table(("function", "C double, ns", "C float, ns", "C rigid, ns", "CasADi from Python, µs",
                   "CasADi buffer API, µs", "CasADi call / C"), rows)


def op_counts(figures: Path) -> str:
    """Rigid inverse dynamics op counts against the literature (``bench.json``)."""
    rows = [(r["arm"], r["n"], r["rigid_flops"], r["luh_walker_paul"], r["balafoutis"],
             f"{r['ratio_to_balafoutis']:.2f}", r["underwater_ops"]["total"])
            for r in _load(figures, "bench.json")["op_counts"]]
    return _table(("arm", "n", "ours", "LWP", "Balafoutis", "ours / Balafoutis", "underwater ops (all kinds)"), rows)


def pinocchio(figures: Path) -> str:
    """Pinocchio against the generated C on the rigid arm (``bench.json``, ``pinocchio``)."""
    r = _load(figures, "bench.json")
    pin, rigid = r["pinocchio"], r["per_call_ns"]["c"]["rigid_double"]
    fns = (("rnea", "rnea"), ("crba", "mass_matrix"), ("aba", "forward_dynamics"))
    rows = [("Pinocchio from C++, ns", *(f"{pin['cpp_ns'][fn]:.0f}" for _, fn in fns)),
            ("generated C (rigid), ns", *(f"{rigid[fn]:.0f}" for _, fn in fns)),
            ("Pinocchio C++ / generated C", *(f"{pin['cpp_over_c'][fn]:.1f}" for _, fn in fns)),
            (f"Pinocchio from Python, ns (call overhead about {pin['python_overhead_ns']:.0f} ns)",
             *(f"{pin[f'{k}_ns']:.0f}" for k, _ in fns))]
    return _table(("", "rnea", "crba (mass matrix)", "aba (forward dynamics)"), rows)


def scaling_fit(figures: Path) -> str:
    """Least-squares fits of the inverse dynamics' cost over joints n and slices N (``bench.json``)."""
    s = _load(figures, "bench.json")["scaling"]
    rows = [(what, f"{s[key]['c0']:.0f}", f"{s[key]['per_joint']:.0f}", f"{s[key]['per_joint_slice']:.1f}",
             f"{s[key]['r2']:.{digits}f}") for what, key, digits in (("operations", "ops_fit", 5), ("ns per call", "ns_fit", 3))]
    return _table(("cost = c0 + a n + b n·N", "c0", "a (per joint)", "b (per joint and slice)", "R²"), rows)


def embedded(figures: Path) -> str:
    """M4F flash, stack and ops of each function (``embedded.json``, written by ``report``)."""
    fns = _load(figures, "embedded.json")["functions"]
    rows = []
    for name, d in fns["double"].items():
        f = fns["float"][name]
        libm = " ".join(s for s in f["undefined_symbols"] if not s.startswith("__")) or "—"
        rows.append((f"`{name}`", f"{d['flash_bytes']} / {f['flash_bytes']}", f["flash_bytes_eval"],
                     f["flash_bytes_with_math_errno"], f"{d['stack_bytes']} / {f['stack_bytes']}",
                     _ops(d["ops"]), libm))
    return _table(("function", "flash B double / float", "`_eval` alone, float", "float without `-fno-math-errno`",
                   "stack B double / float", "ops", "libm (float)"), rows)


def plc(figures: Path) -> str:
    """Host time of the matiec-compiled LREAL blocks against the C (``embedded.json``, ``plc``)."""
    blocks = _load(figures, "embedded.json")["plc"]["blocks"]
    rows = [(f"`{name}`", _ops(b["ops"]), b["ops"]["total"], f"{b['st_ns']:.0f}", f"{b['c_ns']:.0f}",
             f"{b['st_over_c']:.2f}") for name, b in blocks.items()]
    return _table(("block", "ops (add/mul/div/sqrt/log/trig/compare)", "total", "ST ns", "C ns", "ST / C"), rows)


def faults(figures: Path) -> str:
    """The fault cases (``faults.json``, written by ``faults``)."""
    cases = _load(figures, "faults.json")["cases"]
    rows = [(name, c["what"], f"{c['bound_mm']:g}", f"{c['max_mm']:.3f}", f"{c['median_mm']:.3f}",
             f"{c['max_abs_u_V']:.3f}", f"`{c['command']}`") for name, c in cases.items()]
    return _table(("fault", "what", "bound, mm", "max, mm", "median, mm", "max \\|u\\|, V", "reproduce"), rows)


def runtime_parameters(figures: Path) -> str:
    """Cost of runtime fluid and drive parameters (``runtime_parameters.json``, bench/runtime_parameters.py)."""
    r = _load(figures, "runtime_parameters.json")
    host, flash, ins = r["host_ns"], r["m4f_flash_bytes"], r["m4f_controller_step_instructions"]
    ops = {k: {fn: r["ops"][k][fn]["total"] for fn in ("controller_step", "plant_step")} for k in ("baked", "runtime")}
    rows = [(f"`controller_step`, host ns (median of {r['rounds']} alternating rounds)",
             f"{host['baked']['controller_step']:.1f}", f"{host['runtime']['controller_step']:.1f}",
             f"{r['host_ratio']['controller_step']:.3f}"),
            ("`plant_step`, host ns", f"{host['baked']['plant_step']:.1f}", f"{host['runtime']['plant_step']:.1f}",
             f"{r['host_ratio']['plant_step']:.3f}")]
    for fn in ("controller_step", "plant_step"):
        rows.append((f"`{fn}`, M4F float flash B", flash["baked"][fn], flash["runtime"][fn],
                     f"{r['m4f_flash_ratio'][fn]:.3f}"))
    rows.append(("`controller_step`, M4F float emulated instructions", f"{ins['baked']:.0f}",
                 f"{ins['runtime']:.0f}", f"{r['m4f_instruction_ratio']:.3f}"))
    rows.append(("CasADi operations, `controller_step` / `plant_step`",
                 f"{ops['baked']['controller_step']} / {ops['baked']['plant_step']}",
                 f"{ops['runtime']['controller_step']} / {ops['runtime']['plant_step']}",
                 " / ".join(f"{ops['runtime'][fn] / ops['baked'][fn]:.3f}" for fn in ("controller_step", "plant_step"))))
    return _table(("", "baked", "runtime fluid + drive", "ratio"), rows)


def _campaign(figures: Path, folder: str) -> str:
    """Max-error quantiles and failure rate per mode of a committed campaign (``summary.json``)."""
    labels = {k: v["label"] for k, v in _load(figures, "summary.json")["runs"].items()}
    s = _load(figures / folder, "summary.json")
    rows = [(labels[mode], *(f"{m['max_mm_quantiles'][q]:.2f}" for q in ("p50", "p90", "p99", "p100")),
             f"{100 * m['failure_rate']:.1f} %") for mode, m in s["modes"].items()]
    return _table(("mode", "max error p50, mm", "p90", "p99", "max", f"failure rate (> {s['failure_mm']:g} mm)"), rows)


def campaign(figures: Path) -> str:
    """The robustness campaign of the default arm (``campaign/summary.json``)."""
    return _campaign(figures, "campaign")


def campaign_fluid(figures: Path) -> str:
    """The fluid-uncertainty campaign (``campaign_fluid/summary.json``)."""
    return _campaign(figures, "campaign_fluid")


def campaign_throughput(figures: Path) -> str:
    """Runs per second of the campaign engine and of the bare harness (``campaign/scaling.json``,
    bench/campaign_scaling.py)."""
    s = _load(figures / "campaign", "scaling.json")
    rows = [(f"`campaign`, {w} worker{'s' if w > 1 else ''}", f"{s[f'workers_{w}']['runs_per_s']:.2f}",
             f"{1e3 / s[f'workers_{w}']['runs_per_s']:.1f}") for w in (1, 2)]
    rows += [("bare `uwh_run` in a loop in one process", f"{s['bare_library']['runs_per_s']:.2f}",
              f"{s['bare_library']['per_run_ms']:.1f}"),
             ("`uwharness` executable, one process per run", f"{s['bare_executable']['runs_per_s']:.2f}",
              f"{s['bare_executable']['per_run_ms']:.0f}")]
    return _table(("", "runs/s", "per run, ms"), rows)


def durations(figures: Path) -> str:
    """How long the two slow commands took when they made the committed figures (their ``seconds``)."""
    rows = [(f"`{cmd}`", name, f"{_load(figures, name)['seconds']:.0f}")
            for cmd, name in (("report", "embedded.json"), ("bench", "bench.json"))]
    return _table(("command", "writes", "seconds (the run that made it)"), rows)


def hang_cost(figures: Path) -> str:
    """Per-call times of the hang-mode functions in generated C and in process, and the C loops per
    period (``hang_c.json``, bench/hang_c.py)."""
    data = _load(figures, "hang_c.json")
    c, py, loop = data["c_ns_per_call"], data["casadi_ns_per_call"], data["loop"]
    rows = [("`NAME_rnea` (moving base)", f"{c['rnea_moving_base']:.0f}", f"{py['rnea'] / 1e3:.1f}"),
            ("`NAME_base_wrench` (moving base)",
             f"{c['base_wrench_moving_base']:.0f} ({c['base_wrench_moving_base'] / c['rnea_moving_base']:.2f} x rnea)",
             f"{py['base_wrench'] / 1e3:.1f}"),
            ("`NAME_plant_step_unloaded` (fixed-base plant, rk3)", f"{c['plant_step_unloaded']:.0f}", ""),
            ("`NAME_hang_step` (coupled plant, rk3)",
             f"{c['hang_step']:.0f} ({c['hang_step'] / c['plant_step_unloaded']:.1f} x plant step)",
             f"{py['hang_step'] / 1e3:.1f} ({py['hang_step'] / c['hang_step']:.0f} x C)")]
    rows += [(f"`NAME_{fn}`", f"{c[fn]:.0f}", "") for fn in ("hang_load", "controller_law", "static_reaction",
                                                           "station_keeper", "allocation", "hang_log")]
    rows.append((f"loop per period, C ({loop['run']}, {loop['periods']} periods): fixed base / hang holding station",
                 f"{loop['fixed_base_ns_per_period']:.0f} / {loop['hang_station_ns_per_period']:.0f} "
                 f"({loop['hang_station_ns_per_period'] / loop['fixed_base_ns_per_period']:.1f} x)", ""))
    return _table(("function", "generated C, ns", "CasADi in process, us"), rows)


def _mm(value) -> str:
    return "diverged" if value is None else f"{value:.3g}"


def zoo(figures: Path) -> str:
    """The zoo (``zoo.json``, bench/zoo.py): per arm the four runs' max error with main's rules and
    with today's, the observers' share of periods at their bound, the three criteria, today's settings."""
    data = _load(figures, "zoo.json")
    rows = []
    for arm in data["arms"]:
        for label, rules in (("before", "main"), ("after", "now")):
            res = data["labels"].get(label, {}).get(arm)
            if res is None:
                continue
            if "refused" in res:
                why = res["refused"]
                why = why[why.find("field '"):].split(", got")[0] if "field '" in why else why[-90:]
                rows.append((arm, "", rules, f"refused: {why}", "", "", "", "", "", ""))
                continue
            r, d = res["runs"], res["derived"]
            bound = " / ".join(f"{100 * r[k]['observer_bound_share']:.0f} %" for k in ("sacd_observer", "extended_observer"))
            settings = (f"{d['k_p']:g}, {d['k_d']:g}, {1e3 * d['tau_filter']:g}, {d['k_obs']:g}, {d['g_star']:g}"
                        if label == "after" else "")
            rows.append((arm, res["joints"], rules, *(_mm(r[k]["max_mm"]) for k in RUNS), bound,
                         "".join("✓" if v else "✗" for v in res["criteria"].values()), settings))
    return _table(("arm", "n", "rules", "PID", "SACD", "SACD + obs", "extended + obs", "at the bound (obs / ext)",
                   "criteria", "k_p, k_d, tau ms, k_obs, g*"), rows)


def zoo_variants(figures: Path) -> str:
    """The zoo again with other trajectories, drives and periods (``zoo.json``'s variants): how many
    arms meet the three criteria and the worst of each ratio."""
    data = _load(figures, "zoo.json")
    rows = []
    for label, how in data.get("variants", {}).items():
        runs = [r["runs"] for r in data["labels"][label].values() if "runs" in r]
        m = [{k: r[k]["max_mm"] for k in RUNS} for r in runs]
        ok = sum(all(r["criteria"].values()) for r in data["labels"][label].values() if "criteria" in r)
        what = "; ".join([f"trajectories of seed suffix `{how['seed']}`"] * bool(how["seed"])
                         + [line for line in how["sidecar"].splitlines() if "=" in line]
                         + [f"ZETA_MIN = {how.get('zeta_min') or 0:g}"] * (how.get("zeta_min") is not None))
        rows.append((label, what, f"{ok} / {len(data['labels'][label])}",
                     f"{max(x['sacd_observer'] / x['sacd'] for x in m):.2f}",
                     f"{max(x['extended_observer'] / x['sacd'] for x in m):.2f}",
                     f"{min(x['pid'] / x['extended_observer'] for x in m):.1f}",
                     f"{100 * max(r[k]['observer_bound_share'] for r in runs for k in RUNS[2:]):.0f} %"))
    return _table(("variant", "what changed", "arms meeting the criteria", "worst SACD + obs / SACD",
                   "worst extended / SACD", "smallest PID / extended", "most periods at the bound"), rows)


def zoo_tune(figures: Path) -> str:
    """``tune`` on zoo arms (``zoo.json``'s tune): the p95 objective from the derived settings to the
    tuned ones on the training and the held-out draws, the tuned settings, their four runs."""
    rows = []
    for arm, t in _load(figures, "zoo.json").get("tune", {}).items():
        if "failed" in t:
            rows.append((arm, "", f"failed: {t['failed'][-80:]}", "", "", ""))
            continue
        o, s = t["objective_mm"], t["tuned"]
        rows.append((arm, f"{t['trials']} x {t['draws']}",
                     f"{o['baseline']['training']:.3g} / {o['baseline']['held_out']:.3g}",
                     f"{o['tuned']['training']:.3g} / {o['tuned']['held_out']:.3g}",
                     f"{s['k_p']:.3g}, {s['k_d']:.3g}, {1e3 * s['tau_filter']:.3g}, {s['k_obs']:.3g}, {s['g_star']:.3g}",
                     " / ".join(_mm(t["runs"][k]["max_mm"]) for k in RUNS)))
    return _table(("arm", "trials x draws", "p95 derived (training / held-out), mm", "p95 tuned, mm",
                   "tuned k_p, k_d, tau ms, k_obs, g*", "tuned: PID / SACD / obs / extended, mm"), rows)


def pool(figures: Path) -> str:
    """The pool benchmark (bench/pool.py -> pool.json): each rig's mean RMS of roll and pitch changes against
    motion capture and the IMU over the development trials, the roll correlation's range, the trials where
    it does worse than a vehicle that does not move."""
    data = _load(figures, "pool.json")
    rows = []
    still = data["leave_one_out"]["mean"]
    rows.append(("the vehicle does not move", f"{still['mocap']['roll_still_rms_deg']:.2f}",
                 f"{still['mocap']['pitch_still_rms_deg']:.2f}",
                 f"{still['imu']['roll_still_rms_deg']:.2f} / {still['imu']['pitch_still_rms_deg']:.2f}", "", ""))
    for key, label in (("bluerov_example", "the shipped BlueROV2 example (examples/vehicles/, Morgan's mount)"),
                       ("hinsdale_arm_bluerov_vehicle", "the experimenters' arm and mount, the BlueROV2 example's vehicle"),
                       ("hand", "the experimenters' hand calibration (examples/pool/hinsdale_hand.hydro.toml)"),
                       ("leave_one_out", "**fitted, leave one trial out** (identify-rig on the other 12 + baselines)"),
                       ("fitted_in_sample", "fitted on all, the shipped examples/pool/hinsdale.hydro.toml (in sample)")):
        if key not in data:
            continue
        m, scores = data[key]["mean"], data[key]["scores"].values()
        corr = [s["mocap"]["roll_correlation"] for s in scores]
        worse = sum(s["mocap"]["roll_rms_deg"] >= s["mocap"]["roll_still_rms_deg"] or
                    s["mocap"]["pitch_rms_deg"] >= s["mocap"]["pitch_still_rms_deg"] for s in scores)
        rows.append((label, f"{m['mocap']['roll_rms_deg']:.2f}", f"{m['mocap']['pitch_rms_deg']:.2f}",
                     f"{m['imu']['roll_rms_deg']:.2f} / {m['imu']['pitch_rms_deg']:.2f}",
                     f"{min(corr):+.2f} ... {max(corr):+.2f}", f"{worse} of {len(corr)}"))
    e = data["experimenters"]
    rows.append(("the experimenters' own simulation (other trials of the campaign, as quoted)",
                 f"{e['roll_rms_deg']:.1f}", f"{e['pitch_rms_deg']:.1f}", "", "", ""))
    return _table(("rig", "roll RMS, deg (mocap)", "pitch RMS, deg (mocap)", "roll / pitch RMS, deg (IMU)",
                   "roll correlation", "trials worse than still"), rows)


def pool_trials(figures: Path) -> str:
    """Per development trial: the vehicle that does not move, the hand calibration, the leave-one-out fit."""
    data = _load(figures, "pool.json")
    loo, hand = data["leave_one_out"]["scores"], data.get("hand", {}).get("scores", {})
    rows = []
    for name in data["trials"]:
        s, h = loo[name]["mocap"], hand.get(name, {}).get("mocap")
        rows.append((name, f"{s['roll_still_rms_deg']:.2f} / {s['pitch_still_rms_deg']:.2f}",
                     f"{h['roll_rms_deg']:.2f} / {h['pitch_rms_deg']:.2f}" if h else "",
                     f"{s['roll_rms_deg']:.2f} / {s['pitch_rms_deg']:.2f}",
                     f"{loo[name]['imu']['roll_rms_deg']:.2f} / {loo[name]['imu']['pitch_rms_deg']:.2f}",
                     f"{100 * data['left_out_share'][name]:.1f}"))
    return _table(("trial", "still, roll / pitch", "hand calibration", "fitted, left out", "fitted, left out (IMU)",
                   "motion capture left out, %"), rows)


TABLES = {"zoo": zoo, "zoo_tune": zoo_tune, "zoo_variants": zoo_variants, "pool": pool, "pool_trials": pool_trials, "hang_cost": hang_cost, "results": results, "per_call": per_call, "op_counts": op_counts, "embedded": embedded,
          "plc": plc, "faults": faults, "runtime_parameters": runtime_parameters, "durations": durations,
          "pinocchio": pinocchio, "scaling_fit": scaling_fit, "campaign": campaign, "campaign_fluid": campaign_fluid, "campaign_throughput": campaign_throughput}


def render_text(text: str, figures: Path) -> str:
    """``text`` with every marked table replaced by its rendering; an unknown table name is an error."""
    def replace(m: re.Match) -> str:
        name = m.group("name")
        if name not in TABLES:
            raise KeyError(f"unknown table '{name}' (known: {', '.join(TABLES)})")
        return m.group(1) + TABLES[name](figures) + m.group(4)
    return MARKER.sub(replace, text)


def documents(root: Path) -> list[Path]:
    """The Markdown files that may hold tables: the README and docs/*.md."""
    return [root / "README.md"] + sorted((root / "docs").glob("*.md"))


def render(root: Path, figures: Path | None = None) -> list[Path]:
    """Re-render the tables of every document under ``root``; returns the files that changed."""
    figures = figures or root / "docs" / "figures"
    texts = {path: path.read_text() for path in documents(root)}
    rendered = {path: render_text(text, figures) for path, text in texts.items()}   # all, before writing any
    changed = [path for path in texts if rendered[path] != texts[path]]
    for path in changed:
        path.write_text(rendered[path])
    return changed
