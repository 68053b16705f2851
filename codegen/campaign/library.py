"""libuwh (c_harness/library.c) through ctypes: one closed-loop run in memory per call.

The scenario struct is ``scenario_t`` of c_harness/scenario.h as the field table
(``simulation.scenario_fields``) lays it out; at load the library's own key table (each key's offset,
count, bounds and kind) and sizes are compared with it, so that a mismatch is refused naming the field
instead of read as garbage. Each process loads a
library path once (``load``); ``run`` fills the struct from the same values ``write_scenario``
writes for the executable, so a run here and the same scenario through ``uwharness`` agree.
"""
from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..description.parameters import controller_vector, plant_vector
from ..description.settings import Setup
from ..simulation.closed_loop import Run, voltage_limit
from ..simulation.faults import Faults
from ..simulation.scenario_fields import CKey, check_c_keys, ctypes_struct

LIBRARY_NAME = "libuwh.so"
ERR_LEN = 512
SUMMARY_FIELDS = ("max_mm", "median_mm", "max_abs_u_V", "saturated_s", "finite", "diverged_at_s", "periods")


class Summary(ctypes.Structure):
    _fields_ = [(name, ctypes.c_double) for name in SUMMARY_FIELDS]


@dataclass
class Library:
    """A loaded libuwh with its scenario type and a scratch buffer."""
    dll: ctypes.CDLL
    n: int
    scenario_type: type
    reference_cols: int
    p_size: int = 0
    plant_p_size: int = 0

    def scenario(self, setup: Setup, run: Run, x0: np.ndarray, faults: Faults, p=None, plant_p=None):
        """The scenario struct of one run (as ``write_scenario`` writes the file)."""
        c = setup.controller
        sc = self.scenario_type()
        sc.control_period = c.control_period
        sc.plant_substeps = setup.scenario.plant_substeps
        sc.friction_step_time = setup.scenario.friction_step_time
        sc.friction_step_scale = setup.scenario.friction_step_scale
        sc.mode[:] = [float(m) for m in run.mode]
        sc.x0[:] = [float(v) for v in x0]
        sc.arm_sha256 = setup.arm.sha256.encode()
        for name, value in faults.items():
            setattr(sc, name, float(value))
        sc.voltage_limit = voltage_limit(c, faults)
        sc.log_every = 1.0
        sc.p_star_table = 1.0 if c.load_from == "table" else 0.0
        sc.jitter_mean = 1.0 if setup.scenario.jitter_step == "mean" else 0.0
        for name, values, size in (("p", p, self.p_size), ("plant_p", plant_p, self.plant_p_size)):
            default = controller_vector(setup) if name == "p" else plant_vector(setup)
            values = default if values is None else [float(v) for v in values]
            if len(values) != size:
                raise ValueError(f"{name}: {len(values)} values for the library's {size}")
            getattr(sc, name)[:size] = values
        return sc

    def p_star_table(self, reference: np.ndarray, setup: Setup, p=None) -> np.ndarray:
        """P* of every reference row (reference_load with the controller's ``p``): ``run``'s ``p_table``."""
        sc = self.scenario(setup, Run("table", (0.0, 0.0, 0.0), ""), np.zeros(3 * self.n), Faults(), p)
        reference = np.ascontiguousarray(reference, dtype=np.float64)
        table, err = np.empty(len(reference) * self.n), ctypes.create_string_buffer(ERR_LEN)
        if self.dll.uwh_p_star_table(_doubles(reference), len(reference), ctypes.byref(sc), _doubles(table), err,
                                     ERR_LEN) != 0:
            raise RuntimeError(f"uwh_p_star_table refused: {err.value.decode()}")
        return table

    def run(self, reference: np.ndarray, setup: Setup, run: Run, x0: np.ndarray, faults: Faults,
            p=None, plant_p=None, p_table: np.ndarray | None = None) -> dict:
        """One closed loop over ``reference`` (rows of the reference table); returns the summary
        numbers (``SUMMARY_FIELDS``; finite as a bool). The friction step is the setup's scenario's;
        ``p`` / ``plant_p``: the runtime parameters of the controller and the plant (default nominal);
        ``p_table``: ``p_star_table``'s for this ``p`` (controller_law each period: for load_from =
        "reference" the same numbers as controller_step, without its inverse dynamics)."""
        sc = self.scenario(setup, run, x0, faults, p, plant_p)
        reference = np.ascontiguousarray(reference, dtype=np.float64)
        work = np.empty(len(reference) * (1 + self.n))
        out, err = Summary(), ctypes.create_string_buffer(ERR_LEN)
        rc = self.dll.uwh_run(_doubles(reference), len(reference), ctypes.byref(sc), setup.scenario.settle,
                              _doubles(work), None if p_table is None else _doubles(p_table), ctypes.byref(out), err,
                              ERR_LEN)
        if rc != 0:
            raise RuntimeError(f"uwh_run refused the run: {err.value.decode()}")
        result = {name: getattr(out, name) for name in SUMMARY_FIELDS}
        result["finite"] = result["finite"] == 1.0 and all(math.isfinite(result[k]) for k in
                                                           ("max_mm", "median_mm", "max_abs_u_V"))
        return result


def _doubles(a: np.ndarray):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def c_keys(dll: ctypes.CDLL) -> list[CKey]:
    """The scenario key table of a harness build (scenario_key_info of c_harness/scenario.c)."""
    dll.scenario_key_info.restype = ctypes.c_int
    name, offset, size, count = ctypes.c_char_p(), ctypes.c_long(), ctypes.c_long(), ctypes.c_int()
    lo, hi, kind, required = ctypes.c_double(), ctypes.c_double(), ctypes.c_int(), ctypes.c_int()
    keys, i = [], 0
    while dll.scenario_key_info(i, *(ctypes.byref(v) for v in (name, offset, size, count, lo, hi, kind, required))):
        keys.append(CKey(name.value.decode(), offset.value, size.value, count.value, lo.value, hi.value,
                         kind.value, bool(required.value)))
        i += 1
    return keys


@lru_cache(maxsize=4)
def load(path: str) -> Library:
    """The library at ``path``, loaded once per process and checked against this module's types."""
    dll = ctypes.CDLL(str(Path(path).resolve()))
    dll.uwh_abi.restype = ctypes.c_long
    dll.uwh_abi.argtypes = [ctypes.POINTER(ctypes.c_long)] * 6
    sizes = [ctypes.c_long() for _ in range(6)]
    n = dll.uwh_abi(*(ctypes.byref(s) for s in sizes))
    scenario_size, summary_size, reference_cols, is_double, p_size, plant_p_size = (s.value for s in sizes)
    scenario_type = ctypes_struct(n, p_size, plant_p_size)
    if summary_size != ctypes.sizeof(Summary) or not is_double:
        raise RuntimeError(f"{path}: summary size {summary_size} B (double model {bool(is_double)}) does not "
                           f"match this uwcodegen's {ctypes.sizeof(Summary)} B: rebuild the library with this version")
    try:
        check_c_keys(c_keys(dll), scenario_size, n, p_size, plant_p_size)
    except RuntimeError as exc:
        raise RuntimeError(f"{path}: {exc}: rebuild the library with this version") from None
    dll.uwh_run.restype = ctypes.c_int
    doubles = ctypes.POINTER(ctypes.c_double)
    dll.uwh_run.argtypes = [doubles, ctypes.c_long, ctypes.c_void_p, ctypes.c_double, doubles, doubles,
                            ctypes.c_void_p, ctypes.c_char_p, ctypes.c_long]
    dll.uwh_p_star_table.restype = ctypes.c_int
    dll.uwh_p_star_table.argtypes = [doubles, ctypes.c_long, ctypes.c_void_p, doubles, ctypes.c_char_p,
                                     ctypes.c_long]
    return Library(dll, n, scenario_type, reference_cols, p_size, plant_p_size)
