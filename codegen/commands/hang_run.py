"""``python -m codegen run ARM --vehicle``: the paper's four runs in hang mode (Python loop; the C
harness's coupled loop is not built yet): fixed base, the vehicle holding station, and (``--passive``)
thrusters off. Writes OUT/hang_*.csv, OUT/hang_summary.json and OUT/hang.png. With ``--joint-log FILE``:
the passive vehicle's response to a recorded joint motion, OUT/vehicle_response.csv (IMU and
motion-capture columns, simulation.prescribed)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..description.settings import Setup
from ..progress import Progress
from ..simulation.closed_loop import RUNS, LoopFunctions, log_columns, simulate
from ..simulation.harness_io import write_log
from ..simulation.hang import HangFunctions, hang_columns, simulate_hang
from ..simulation.trajectory import reference


def summarise(log: np.ndarray, cols: list[str], settle: float, ts: float) -> dict:
    after = log[:, 0] >= settle
    err = log[after, cols.index("err_mm")]
    s = {"max_err_mm": float(err.max()), "rms_err_mm": float(np.sqrt(np.mean(err ** 2)))}
    if "veh_x" in cols:
        pos = log[:, [cols.index(c) for c in ("veh_x", "veh_y", "veh_z")]]
        att = log[:, [cols.index(c) for c in ("roll", "pitch", "yaw")]]
        s.update(max_drift_mm=float(np.linalg.norm(pos, axis=1).max() * 1e3),
                 max_roll_pitch_yaw_deg=[float(x) for x in np.degrees(np.abs(att).max(axis=0))],
                 saturated_s=float(log[:, cols.index("saturated")].sum() * ts))
    return s


def plot_hang(path: Path, fixed: dict, hang: dict, setup: Setup) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cols = hang_columns(setup.arm.n, len(setup.vehicle.thrusters))
    fig, (ax_e, ax_p, ax_a) = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    for i, run in enumerate(RUNS):
        if run.name not in hang:
            continue
        line, = ax_e.semilogy(hang[run.name][:, 0], np.maximum(hang[run.name][:, cols.index("err_mm")], 1e-3),
                              lw=1.0, label=f"{i + 1}: {run.label}, hang")
        ax_e.semilogy(fixed[run.name][:, 0], np.maximum(fixed[run.name][:, -1], 1e-3), lw=0.8, ls="--",
                      color=line.get_color(), label=f"{i + 1}: fixed base")
        pos = hang[run.name][:, [cols.index(c) for c in ("veh_x", "veh_y", "veh_z")]]
        ax_p.plot(hang[run.name][:, 0], np.linalg.norm(pos, axis=1) * 1e3, lw=1.0, color=line.get_color())
        att = hang[run.name][:, [cols.index(c) for c in ("roll", "pitch", "yaw")]]
        ax_a.plot(hang[run.name][:, 0], np.degrees(np.abs(att).max(axis=1)), lw=1.0, color=line.get_color())
    ax_e.set_ylabel("gripper error (world), mm")
    ax_p.set_ylabel("vehicle drift |p|, mm")
    ax_a.set_ylabel("max |roll, pitch, yaw|, deg")
    ax_a.set_xlabel("t, s")
    ax_e.set_title(f"{setup.arm.name}: hang mode (station keeping) vs fixed base, Python loop")
    for ax in (ax_e, ax_p, ax_a):
        ax.grid(True, which="both", alpha=0.3)
    ax_e.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main_response(setup: Setup, log_path: Path, out: Path, progress=None, imu=None, start: str = "trim") -> Path:
    """``run ARM --joint-log FILE [--imu FILE --start recorded]``: the passive vehicle's response to the
    recorded joint motion, OUT/vehicle_response.csv (times on the vehicle sensors' clock)."""
    from ..description.recorded import read_attitude, read_joint_log
    from ..paths import UsageError
    from ..simulation.prescribed import IMU_COLUMNS, Recorded, respond
    progress = progress or Progress()
    log = read_joint_log(log_path, setup.arm.n, setup.log)
    begin = None
    if start == "recorded" or imu is not None:
        if imu is None:
            raise UsageError("--start recorded: give the trial's IMU file with --imu")
        if setup.log is None or setup.log.imu is None:
            raise UsageError(f"--imu {imu}: {setup.arm.source} has no [log.imu] table mapping its columns: add one")
        sensor = read_attitude(imu, setup.log.imu, "imu")
        begin = Recorded.from_imu(sensor, log.t[0]) if start == "recorded" else None
    rows = respond(setup, log.t, log.q, start=begin)
    out.mkdir(parents=True, exist_ok=True)
    write_log(out / "vehicle_response.csv", IMU_COLUMNS, rows)
    att = np.degrees(rows[:, 8:10] - rows[0, 8:10])
    progress(f"passive vehicle: start roll {np.degrees(rows[0, 8]):.2f} deg, pitch {np.degrees(rows[0, 9]):.2f} deg "
             f"({'recorded' if begin else 'trim'}); largest change roll {np.abs(att[:, 0]).max():.2f} deg, pitch "
             f"{np.abs(att[:, 1]).max():.2f} deg; wrote {out}/vehicle_response.csv")
    return out / "vehicle_response.csv"


def main_hang(setup: Setup, out: Path, trajectory=None, passive: bool = False, progress=None) -> dict:
    progress = progress or Progress()
    out.mkdir(parents=True, exist_ok=True)
    ref = reference(setup, trajectory)
    n, ts, settle = setup.arm.n, setup.controller.control_period, setup.scenario.settle
    cols = hang_columns(n, len(setup.vehicle.thrusters))
    fixed_fns, hang_fns = LoopFunctions.of(setup), HangFunctions.of(setup)
    fixed, hang, summary = {}, {}, {"arm": setup.arm.name, "settle_s": settle, "runs": {},
                                    "loop": "Python (the C harness has no coupled loop yet)"}
    modes = ("station", "passive") if passive else ("station",)
    for run in RUNS:
        fixed[run.name] = simulate(setup, ref, run, fixed_fns)
        write_log(out / f"hang_{run.name}_fixed.csv", log_columns(n), fixed[run.name])
        entry = {"label": run.label, "fixed": summarise(fixed[run.name], log_columns(n), settle, ts)}
        for mode in modes:
            log = simulate_hang(setup, ref, run, mode, hang_fns)
            write_log(out / f"hang_{run.name}_{mode}.csv", cols, log)
            entry[mode] = summarise(log, cols, settle, ts)
            if mode == "station":
                hang[run.name] = log
        summary["runs"][run.name] = entry
        progress(f"  {run.label}: fixed {entry['fixed']['max_err_mm']:.2f} mm, hang "
                 f"{entry['station']['max_err_mm']:.2f} mm, drift {entry['station']['max_drift_mm']:.2f} mm")
    plot_hang(out / "hang.png", fixed, hang, setup)
    (out / "hang_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    progress(f"wrote {out}/hang_summary.json, hang.png and the CSVs")
    return summary
