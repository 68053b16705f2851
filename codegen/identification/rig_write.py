"""What ``identify-rig`` writes: the sidecar with the fitted rig (``NAME_identified.hydro.toml``, edited as
text so that its comments stay, read back and checked), ``rig_identification.json`` and the plot of
measured against predicted roll and pitch per trial."""
from __future__ import annotations

import re
from dataclasses import asdict
from pathlib import Path

import numpy as np

from .rig import RigFit
from .rig_data import SCORE_PRE
from .write import _KEY, _put, _table


def _fmt(values) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def _added_mass(m) -> str:
    a = np.array(m, dtype=float)
    if np.count_nonzero(a - np.diag(np.diag(a))) == 0:
        return _fmt(np.diag(a))
    return "[" + ", ".join(_fmt(r) for r in a) + "]"


def _note(fit: RigFit, field: str) -> str:
    """The comment of a written vehicle field: its fitted entries with 2-sigma errors, and those kept."""
    fitted, kept = [], []
    for e in fit.estimates:
        if e.name.startswith(f"vehicle.{field}["):
            idx = e.name[len(f"vehicle.{field}"):]
            if e.identifiable:
                fitted.append(f"{idx} {e.value:.5g} +- {2 * e.std_error:.2g} (2 sigma)")
            else:
                kept.append(idx)
    if field == "buoyancy":
        h = fit.heave
        fitted.append(f"from the heave drift, +- {2 * h['std_error_N']:.2g} N (2 sigma), with the heave damping as given")
    if field == "cb":
        fitted.insert(0, "x, y from the attitude at rest (IMU)")
    text = "identified: " + "; ".join(fitted) if fitted else ""
    if kept:
        text += ("; " if text else "") + f"not identifiable from these trials, kept: {', '.join(kept)}"
    return text


HEADER = "# Written by python -m codegen identify-rig: the fields marked 'identified' were fitted to recorded trials\n"


def identified_sidecar(text: str, fit: RigFit) -> str:
    """The sidecar text with the fitted [vehicle] fields and [log] time_offset written in place."""
    veh = fit.vehicle
    lines = text.splitlines()
    start, end = _table(lines, "vehicle", None)
    if start is not None:                       # buoyancy replaces a given volume
        lines[start + 1:end] = [ln for ln in lines[start + 1:end] if not re.match(_KEY.format("volume"), ln)]
    values = {"buoyancy": repr(float(veh.buoyancy)), "cb": _fmt(veh.cb), "added_mass": _added_mass(veh.added_mass),
              "linear_damping": _fmt(veh.linear_damping), "quadratic_damping": _fmt(veh.quadratic_damping)}
    for key, value in values.items():
        _put(lines, "vehicle", None, f"{key} = {value}    # {_note(fit, key)}", key)
    offset = next(e for e in fit.estimates if e.name == "log.time_offset")
    comment = (f"identified: {offset.value:.4g} +- {2 * offset.std_error:.2g} s (2 sigma)" if offset.identifiable
               else "kept: not identifiable from these trials")
    _put(lines, "log", None, f"time_offset = {float(fit.time_offset)!r}    # {comment}", "time_offset")
    trials = ", ".join(fit.trials)
    head = HEADER + f"# (moves: {trials}; rig_identification.json has the details), the rest is as in the file it started from.\n"
    if lines and lines[0] + "\n" == HEADER:          # a file identify-rig wrote before: its header replaced
        lines = lines[2:]
    return head + "\n".join(lines) + "\n"


def check_written(setup, fit: RigFit) -> None:
    """The written sidecar reads back with the fitted values."""
    v, w = setup.vehicle, fit.vehicle
    for key in ("buoyancy", "cb", "added_mass", "linear_damping", "quadratic_damping"):
        if not np.allclose(np.array(getattr(v, key), float), np.array(getattr(w, key), float), rtol=1e-12, atol=1e-15):
            raise RuntimeError(f"vehicle.{key}: the identified sidecar reads back {getattr(v, key)}, not {getattr(w, key)}")
    if abs(setup.log.time_offset - fit.time_offset) > 1e-12:
        raise RuntimeError(f"log.time_offset: reads back {setup.log.time_offset}, not {fit.time_offset}")


def summary(fit: RigFit, scores: dict, trials: list[str], seconds: float) -> dict:
    return {
        "trials": trials, "fitted_moves": list(fit.trials), "seconds": seconds,
        "method": {"net_buoyancy": "heave drift: B - W = D_l,z v + D_q,z |v| v, motion capture's vertical speed",
                   "cb_xy": "equation error: zero angular acceleration at the IMU's attitude in rest windows",
                   "simulation": "scipy.optimize.least_squares (trf, bounds, 2-point Jacobian) on the score's residual, "
                                 "the fast model (model.passive.frozen_response_ode)"},
        "parameters": [asdict(e) for e in fit.estimates],
        "singular_values": list(fit.singular_values),
        "correlation": [list(r) for r in fit.correlation],
        "correlation_order": [e.name for e in fit.estimates if e.identifiable],
        "heave": fit.heave, "rest": fit.rest,
        "fit_residual_rms_deg": fit.residual_rms_deg, "evaluations": fit.nfev,
        "replay": scores,
        "mean_rms_deg": _means(scores),
    }


def _means(scores: dict) -> dict:
    out = {}
    for sensor in ("mocap", "imu"):
        got = [s[sensor] for s in scores.values() if sensor in s]
        if got:
            out[sensor] = {k: float(np.mean([g[k] for g in got])) for k in
                           ("roll_rms_deg", "pitch_rms_deg", "roll_still_rms_deg", "pitch_still_rms_deg")}
    out["trials"] = len(scores)
    return out


def plot(path: Path, curves: dict, name: str) -> None:
    """Measured (motion capture, IMU) and predicted roll and pitch changes per trial."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = list(curves)
    fig, axes = plt.subplots(len(names), 2, figsize=(11, 1.9 * len(names) + 0.6), squeeze=False)
    for row, trial in zip(axes, names):
        c = curves[trial]
        for ax, k, label in zip(row, (0, 1), ("roll", "pitch")):
            for key, style in (("mocap", dict(color="k", lw=0.9)), ("imu", dict(color="tab:gray", lw=0.8, ls=":")),
                               ("predicted", dict(color="tab:blue", lw=1.0))):
                if key in c:
                    ax.plot(c[key][0], np.degrees(c[key][1][:, k]), label=key, **style)
            ax.axvline(c["start_time"], color="tab:green", lw=0.6)
            ax.set_ylabel(f"{label} change, deg", fontsize=7)
            ax.set_title(f"{trial}: {label}", fontsize=8)
            ax.grid(alpha=0.3)
            ax.tick_params(labelsize=7)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"{name}: measured and predicted vehicle attitude (change from the {SCORE_PRE:g} s before the move)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
