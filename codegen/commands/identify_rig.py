"""``python -m codegen identify-rig ARM [--hydro F] --trials FILE [--trial NAME ...] [--out DIR]``: fit the
vehicle's restoring terms, rotational damping, added rotational inertia and the clock offset to recorded
trials (identification.rig), replay every trial with the full model and write DIR/NAME_identified.hydro.toml
(or NAME_identified.toml for an arm file), DIR/rig_identification.json and DIR/rig_identification.png.
A bad trial file is exit 2 naming it; a fit that fails or lands on a non-physical or unstable vehicle is
exit 1; in both cases nothing is written."""
from __future__ import annotations

import json
import shutil
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from ..description.load import load_setup
from ..description.recorded import read_trials
from ..description.schema import ArmFileError
from ..description.settings import Setup
from ..identification.rig import RigFit, fit_rig
from ..identification.rig_data import load_trial, replay_scores
from ..identification.rig_write import check_written, identified_sidecar, plot, summary
from ..paths import UsageError
from ..progress import Progress


def selected(trials, names: list[str] | None):
    if not names:
        return list(trials)
    known = {t.name: t for t in trials}
    unknown = [n for n in names if n not in known]
    if unknown:
        raise UsageError(f"--trial {unknown[0]}: no such trial in the trials file (it has {', '.join(known)})")
    return [known[n] for n in names]


def run_identify_rig(setup: Setup, arm_file, hydro, trials_file, names, out: Path, progress=None) -> dict:
    progress = progress or Progress()
    t0 = time.monotonic()
    if setup.vehicle is None:
        raise UsageError(f"{setup.arm.source}: no [vehicle] section: the rig to fit is the vehicle's")
    trials = selected(read_trials(trials_file), names)
    data = [load_trial(setup, t) for t in trials]
    progress(f"read {len(data)} trials ({sum(d.start_time is not None for d in data)} with a move)")
    fit = fit_rig(setup, data, progress)
    path, text = _source(setup, arm_file, hydro)
    new_text = identified_sidecar(text, fit)
    name = f"{setup.arm.name}_identified" + (".hydro.toml" if setup.link_names else ".toml")
    with tempfile.TemporaryDirectory() as tmp:           # everything made and checked before OUT is touched
        tmp = Path(tmp)
        (tmp / name).write_text(new_text)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                new = load_setup(arm_file, tmp / name) if setup.link_names else load_setup(tmp / name)
        except ArmFileError as exc:
            raise RuntimeError(f"the identified description does not load: {exc}") from None
        check_written(new, fit)
        scores, curves = {}, {}
        for d in data:
            if d.start_time is not None:
                scores[d.name], curves[d.name] = replay_scores(new, d)
        _report(fit, scores, progress)
        result = summary(fit, scores, [t.name for t in trials], time.monotonic() - t0)
        (tmp / "rig_identification.json").write_text(json.dumps(result, indent=2, default=float) + "\n")
        plot(tmp / "rig_identification.png", curves, setup.arm.name)
        out.mkdir(parents=True, exist_ok=True)
        for f in (name, "rig_identification.json", "rig_identification.png"):
            shutil.move(str(tmp / f), out / f)
    progress(f"wrote {out / name}, rig_identification.json and rig_identification.png")
    return result


def _source(setup: Setup, arm_file, hydro) -> tuple[Path, str]:
    path = Path(hydro) if setup.link_names else Path(arm_file)
    return path, path.read_text()


def _report(fit: RigFit, scores: dict, progress) -> None:
    print(f"{'parameter':30s} {'file':>10s} {'identified':>11s} {'+- 2 sigma':>11s}  note")
    for e in fit.estimates:
        value = f"{e.value:11.5g}" if e.identifiable else f"{'-':>11s}"
        err = f"{2 * e.std_error:11.3g}" if e.identifiable else f"{'':11s}"
        print(f"{e.name:30s} {e.prior:10.5g} {value} {err}  {e.note}")
    print(f"buoyancy {fit.vehicle.buoyancy:.4f} N (heave drift), cb {np.round(fit.vehicle.cb, 5).tolist()} m")
    for name, s in scores.items():
        m = s.get("mocap") or s.get("imu")
        print(f"  {name}: roll {m['roll_rms_deg']:.2f} deg, pitch {m['pitch_rms_deg']:.2f} deg RMS "
              f"(vehicle still: {m['roll_still_rms_deg']:.2f}, {m['pitch_still_rms_deg']:.2f})")
    if scores:
        key = "mocap" if all("mocap" in s for s in scores.values()) else "imu"
        mean = np.mean([[s[key]["roll_rms_deg"], s[key]["pitch_rms_deg"]] for s in scores.values() if key in s], axis=0)
        progress(f"replayed {len(scores)} trials with the full model: mean RMS roll {mean[0]:.3f} deg, pitch "
                 f"{mean[1]:.3f} deg against {'motion capture' if key == 'mocap' else 'the IMU'}")
