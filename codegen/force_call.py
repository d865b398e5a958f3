"""The generated force stage called from Python: ``Prepared`` runs it after the blocks.

A ``ForceStep`` owns one ``NAME_forces_state`` (allocated by numpy, set up by the C's init, freed
with the step), so consecutive calls warm-start as they do on a robot. Its call passes pointers
into the prepared call's own buffers: nothing is converted or copied in Python.
"""

from __future__ import annotations

import ctypes
import weakref
from dataclasses import dataclass

import numpy as np

from fundamental.errors import FundamentalError

STATUS = {0: "optimal", 1: "infeasible", 2: "bad input", 3: "failed", 4: "unbounded", 5: "inaccurate",
          6: "rank changed"}


@dataclass
class Forces:
    """The force stage's answer at one posture: ``status`` (``STATUS``) and, where solved, the
    contact forces f (N), the coordinates z in the basis E of range R_f within ker G_b, the
    smallest margin (N), the rank of R_f, the solver's flag (DAQP's exit flag; the interior
    point's iterations) and the force scale. With the ``margin`` objective an infeasible load
    keeps the best point: f, z and its margin, below zero (how far from feasible)."""
    status: str
    code: int
    f: np.ndarray | None
    z: np.ndarray | None
    E: np.ndarray | None
    margin: float
    rank: int
    solver_flag: int
    scale: float

    @property
    def ok(self) -> bool:
        """Solved and checked against every margin (optimal, or optimal after a rank change)."""
        return self.code in (0, 6)


class ForceStep:
    """The force stage of a loaded evaluator (``ev.meta['forces']``), with its state."""

    def __init__(self, lib, name: str, stage: dict):
        self.n_f, self.objective = stage["n_f"], stage.get("objective")
        size = getattr(lib, f"{name}_forces_state_size")
        size.restype = ctypes.c_size_t
        self._state = np.zeros(-(-size() // 8), dtype=np.float64)  # 8-byte aligned, as the struct needs
        init = getattr(lib, f"{name}_forces_init")
        if init(ctypes.c_void_p(self._state.ctypes.data)) != 0:
            raise FundamentalError(f"{name}_forces_init: the solver's workspace could not be allocated")
        # the solver's workspace freed with the step (or at exit), the library and the state kept alive till then
        weakref.finalize(self, _release, getattr(lib, f"{name}_forces_free"), self._state)
        self._call = getattr(lib, f"{name}_forces")
        self._call.restype = ctypes.c_int
        self._info = getattr(lib, f"{name}_forces_info")
        self.f, self.z = np.zeros(self.n_f), np.zeros(self.n_f)
        self._margin, self._counts, self._scale = ctypes.c_double(), (ctypes.c_int * 3)(), ctypes.c_double()
        self._E = ctypes.POINTER(ctypes.c_double)()

    def __call__(self, f_0: int, R_f: int, G_b: int) -> Forces:
        """The optimum from the blocks at these addresses (the prepared call's buffers)."""
        p = ctypes.c_void_p
        code = self._call(p(f_0), p(R_f), p(G_b), p(self.f.ctypes.data), p(self.z.ctypes.data),
                          ctypes.byref(self._margin), p(self._state.ctypes.data))
        self._info(p(self._state.ctypes.data), self._counts, ctypes.byref(self._scale), ctypes.byref(self._E))
        n_z, rank, flag = self._counts
        solved = code in (0, 5, 6) or (code == 1 and self.objective == "margin" and np.isfinite(self._margin.value))
        E = np.ctypeslib.as_array(self._E, shape=(max(n_z, 0), self.n_f)).T.copy() if solved and n_z > 0 else None
        return Forces(STATUS.get(code, f"code {code}"), code, self.f.copy() if solved else None,
                      self.z[:n_z].copy() if solved else None, E, self._margin.value, rank, flag, self._scale.value)


def _release(free, state: np.ndarray):
    """Free the solver's workspace held in ``state`` (a finalizer: the state stays alive until it ran)."""
    free(ctypes.c_void_p(state.ctypes.data))
