"""Contact normal forces, read once per control update: the wheels' loads (for the traction-limited
drive) and the episode's physics diagnostics (peak contact force, peak chassis acceleration,
MuJoCo warnings).

The normal force of contact ``i`` comes from the constraint forces ``efc_force`` of its rows: with
the pyramidal friction cone (MuJoCo's default) the normal force is the sum of the contact's
``2 (dim − 1)`` pyramid-edge forces; with the elliptic cone it is the first row. This is what
``mujoco.mj_contactForce`` returns as the normal component, for all contacts in a few numpy calls.
With the elliptic cone (the arena's) the MuJoCo world reads them with the compiled
:meth:`ContactMonitor.sample_compiled` and :meth:`ContactMonitor.sample_peaks_compiled`
(:mod:`aavsim.physics._kernels`): the same loads and peaks, one call each.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from aavsim.physics import _kernels

FloatArray = NDArray[np.float64]


class ContactMonitor:
    """Per-wheel loads and the episode's peaks, sampled after every control update.

    Args:
        model, data: the compiled model and its data.
        vehicles: vehicle handles (``wheel_geoms``, ``dof_adr``).
        timestep_s: the MuJoCo timestep, reported by :meth:`diagnostics`.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, vehicles: Sequence[Any],
                 timestep_s: float) -> None:
        self.model, self.data, self.timestep_s = model, data, timestep_s
        self._elliptic = int(model.opt.cone) == int(mujoco.mjtCone.mjCONE_ELLIPTIC)
        n = len(vehicles)
        #: geom id → wheel slot 4·i + w (−1 for geoms that are no wheel).
        self._slot = np.full(model.ngeom + 1, -1, dtype=np.int64)
        for i, v in enumerate(vehicles):
            for w, g in enumerate(v.wheel_geoms):
                if g >= 0:
                    self._slot[g] = 4 * i + w
        self._n_slots = 4 * n
        self._lin = np.array([[v.dof_adr + k for k in range(3)] for v in vehicles],
                             dtype=np.int64).reshape(-1, 3)
        self._lin_flat = self._lin.ravel()
        self._acc_flat = np.zeros(3 * n)
        self._acc_buf = self._acc_flat.reshape(n, 3)  # a view: np.take writes the flat array
        self.wheel_loads_n = np.zeros((n, 4))
        #: The compiled reads (:meth:`sample_compiled`, :meth:`sample_peaks_compiled`): the peaks
        #: mirrored in an array (force, |a|, |a|²) the kernels update, and views captured once.
        self._peaks = np.zeros(3)
        self._lin_c = np.ascontiguousarray(self._lin)
        self._qacc = data.qacc
        self._loads_flat = self.wheel_loads_n.reshape(-1)  # a view
        self.reset()

    def reset(self) -> None:
        """Forget the peaks (a new episode)."""
        self.peak_force_n, self.peak_body, self.peak_accel_mps2, self._peak_a2 = 0.0, "", 0.0, 0.0
        self.wheel_loads_n[:] = 0.0
        self._peaks[:] = 0.0

    def normal_forces(self) -> FloatArray:
        """(ncon,) normal force of every active contact (N)."""
        d = self.data
        ncon = int(d.ncon)
        if not ncon:
            return np.zeros(0)
        con = d.contact
        adr = con.efc_address[:ncon]
        if self._elliptic:
            return np.asarray(d.efc_force[adr], dtype=float)
        rows = 2 * (con.dim[:ncon] - 1)
        width = int(rows.max())
        if width <= 1:
            return np.asarray(d.efc_force[adr], dtype=float)
        k = np.arange(width)[None, :]
        mask = k < rows[:, None]
        return (d.efc_force[np.where(mask, adr[:, None] + k, adr[:, None])] * mask).sum(axis=1)

    def sample(self) -> None:
        """Read the contacts and accelerations of the last physics step."""
        d = self.data
        normal = self.normal_forces()
        self.wheel_loads_n[:] = 0.0
        if normal.size:
            con = d.contact
            ncon = normal.size
            g1, g2 = con.geom1[:ncon], con.geom2[:ncon]
            slot = np.maximum(self._slot[g1], self._slot[g2])
            on_wheel = slot >= 0
            if on_wheel.any():
                self.wheel_loads_n.ravel()[:] = np.bincount(slot[on_wheel], normal[on_wheel],
                                                            minlength=self._n_slots)[:self._n_slots]
            k = int(np.argmax(normal))
            if normal[k] > self.peak_force_n:
                self.peak_force_n = float(normal[k])
                self.peak_body = self._body_name(int(g1[k]), int(g2[k]))
        if self._lin.size:
            acc = d.qacc[self._lin]
            a = float(np.sqrt((acc * acc).sum(axis=1)).max())
            if a > self.peak_accel_mps2:
                self.peak_accel_mps2, self._peak_a2 = a, a * a

    def sample_peaks(self) -> None:
        """Only the peaks (largest contact normal force and chassis acceleration) of the last
        physics step: the cheap read made after every step (the wheel loads stay those of the
        last :meth:`sample`). Upper bounds first (the largest constraint force, the sum of the
        vehicles' squared accelerations), the exact values only when a bound passes the peak;
        the body of a contact is looked up only when it sets a new peak."""
        d = self.data
        ncon, nefc = d.ncon, d.nefc
        # With the elliptic cone every contact's normal force is one of the constraint forces:
        # their maximum bounds it, and the contacts are read only when that bound passes the peak.
        if ncon and (not self._elliptic or d.efc_force[:nefc].max() > self.peak_force_n):
            con = d.contact
            normal = d.efc_force[con.efc_address[:ncon]] if self._elliptic else self.normal_forces()
            if normal.max() > self.peak_force_n:
                k = int(normal.argmax())
                self.peak_force_n = float(normal[k])
                self.peak_body = self._body_name(int(con.geom1[k]), int(con.geom2[k]))
        if self._lin_flat.size:
            acc = self._acc_flat
            np.take(d.qacc, self._lin_flat, out=acc)
            # The sum over all vehicles bounds each one's |a|²: most steps stop here.
            if acc.dot(acc) > self._peak_a2:
                a2 = float((self._acc_buf * self._acc_buf).sum(axis=1).max())
                if a2 > self._peak_a2:
                    self._peak_a2 = a2
                    self.peak_accel_mps2 = math.sqrt(a2)

    def sample_compiled(self) -> None:
        """:meth:`sample` by one compiled call (:func:`aavsim.physics._kernels.contact_loads`,
        the same values); the pyramidal cone takes :meth:`sample`."""
        if not self._elliptic:
            self.sample()
            return
        d = self.data
        con = d.contact
        k, accel = _kernels.contact_loads(d.efc_force, con.efc_address, con.geom, d.ncon, self._slot,
                                          self._loads_flat, self._qacc, self._lin_c, self._peaks)
        if k >= 0:
            self.peak_force_n = float(self._peaks[0])
            self.peak_body = self._body_name(int(con.geom[k, 0]), int(con.geom[k, 1]))
        if accel:
            self.peak_accel_mps2, self._peak_a2 = float(self._peaks[1]), float(self._peaks[2])

    def sample_peaks_compiled(self) -> None:
        """:meth:`sample_peaks` by one compiled call (:func:`aavsim.physics._kernels.step_peaks`;
        the same peaks, the acceleration's exact |a|² read every step instead of after the
        bound); the contacts are read here only when the largest constraint force passes the
        peak. The pyramidal cone takes :meth:`sample_peaks`."""
        if not self._elliptic:
            self.sample_peaks()
            return
        d = self.data
        flags = _kernels.step_peaks(d.efc_force, d.nefc, d.ncon, self._qacc, self._lin_c, self._peaks)
        if flags & 1:
            self.peak_accel_mps2, self._peak_a2 = float(self._peaks[1]), float(self._peaks[2])
        if flags & 2:
            con = d.contact
            normal = d.efc_force[con.efc_address[:d.ncon]]
            if normal.max() > self.peak_force_n:
                k = int(normal.argmax())
                self.peak_force_n = float(normal[k])
                self._peaks[0] = self.peak_force_n
                self.peak_body = self._body_name(int(con.geom1[k]), int(con.geom2[k]))

    def _body_name(self, g1: int, g2: int) -> str:
        """Name of the contact's body that is not the world (terrain) body."""
        m = self.model
        b1, b2 = int(m.geom_bodyid[g1]), int(m.geom_bodyid[g2])
        b = b2 if b1 == 0 else b1
        return str(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or f"body {b}")

    def diagnostics(self) -> dict[str, Any]:
        """``{"peak_contact_force_N", "peak_contact_body", "peak_accel_mps2", "warnings",
        "timestep_s"}`` (see :meth:`aavsim.physics.MujocoTruth.diagnostics`)."""
        warnings = {mujoco.mjtWarning(i).name: int(w.number)
                    for i, w in enumerate(self.data.warning) if w.number}
        return {"peak_contact_force_N": self.peak_force_n, "peak_contact_body": self.peak_body,
                "peak_accel_mps2": self.peak_accel_mps2, "warnings": warnings,
                "timestep_s": self.timestep_s}


__all__ = ["ContactMonitor"]
