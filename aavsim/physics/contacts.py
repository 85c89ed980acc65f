"""Contact normal forces, read once per control update: the wheels' loads (for the traction-limited
drive) and the episode's physics diagnostics (peak contact force, peak chassis acceleration,
MuJoCo warnings).

A chassis acceleration is attributed to a collision when it is read in a physics step in which
that vehicle's fender touches another vehicle's: the force that accelerates it is then the
collision's. Such steps go to the event's ``peak_accel_mps2`` (:class:`VehicleContactEvent`);
every other step to ``peak_accel_no_collision_mps2``, the vehicle's own dynamics (terrain, water,
drive, brake), which is where a contact artefact would show. A collision's rebound is the
collision's too: for :data:`SETTLE_S` after a vehicle's fender last touched another's (until the
end of the control update in which that time has passed), its steps count neither as a contact
step nor as its own dynamics but as the collision's settling (the fenders have let go; the tyres
and suspension still return the impulse). ``peak_accel_mps2`` is the largest of the three. The
vehicle–vehicle contacts are read only while :meth:`ContactMonitor._vehicles_near` says two
vehicles may touch, and the accelerations in Python only in the steps in which some do; every
other step takes the compiled reads.

A hull that touches the terrain or a victim is a *strike* (the hull box meets the ground, or runs
into a victim not yet rescued): every such step is read (:meth:`ContactMonitor._read_strikes`; in
the compiled step loop after :func:`aavsim.physics._kernels.hull_strikes` says one happened), and
the strikes are counted per kind (contacts of a vehicle's hull with that kind less than
:data:`CONTACT_EVENT_GAP_S` apart are one), with the largest total normal force between the hull
and that kind and the struck chassis' largest acceleration in those steps. They are reported
beside the totals, not taken out of them: ``peak_contact_force_N`` and both acceleration peaks
still hold every step.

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
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from aavsim.physics import _kernels

FloatArray = NDArray[np.float64]

#: Two vehicles' contacts less than this apart (s) are one contact event.
CONTACT_EVENT_GAP_S = 1.0
#: A vehicle's steps for this long after its fender last touched another vehicle's are the
#: collision's rebound (s), not its own dynamics (measured: rebound peaks 0.14–0.36 s after the
#: last touch, at 2–3 g).
SETTLE_S = 0.5
#: Slack added to the vehicles' reach when deciding whether two of them may touch within the
#: next control update (m).
NEAR_SLACK_M = 1.0
_NO_EVENTS: tuple[VehicleContactEvent, ...] = ()  # no pair of vehicles touches
#: The strike kinds, by their ``strike_of`` code (:func:`aavsim.physics._kernels.hull_strikes`).
STRIKE_KINDS = {_kernels.STRIKE_TERRAIN: "terrain", _kernels.STRIKE_VICTIM: "victim"}


@dataclass(slots=True)
class VehicleContactEvent:
    """One vehicle–vehicle contact event (a bump, see :data:`CONTACT_EVENT_GAP_S`).

    Attributes:
        t_s: simulated time of its first touch (s).
        vehicles: the two vehicles' indices (i, j), i < j.
        closing_speed_mps: their chassis' relative velocity along the line between them at
            the first touch, positive when approaching (m/s).
        peak_force_n: the largest total normal force between the two during the event (N).
        peak_accel_mps2: the largest chassis acceleration of either of the two in a step in which
            they touch (m/s², gravity excluded, as ``peak_accel_mps2`` of the diagnostics).
    """

    t_s: float
    vehicles: tuple[int, int]
    closing_speed_mps: float
    peak_force_n: float
    peak_accel_mps2: float = 0.0


class ContactMonitor:
    """Per-wheel loads and the episode's peaks, sampled after every control update.

    Args:
        model, data: the compiled model and its data.
        vehicles: vehicle handles (``wheel_geoms``, ``dof_adr``).
        timestep_s: the MuJoCo timestep, reported by :meth:`diagnostics`.
        update_interval_s: time between two calls of :meth:`sample` (the control update; the
            window of ``peak_accel_window_mps2``); default the timestep.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, vehicles: Sequence[Any],
                 timestep_s: float, update_interval_s: float | None = None) -> None:
        self.model, self.data, self.timestep_s = model, data, timestep_s
        self.update_interval_s = timestep_s if update_interval_s is None else update_interval_s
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
        self.wheel_loads_n = np.zeros((n, 4))
        self._init_vehicle_contacts(vehicles)
        self._init_strikes(vehicles)
        self._vel_prev: list[float] = [0.0] * (3 * n)
        #: The compiled reads (:meth:`sample_compiled`, :meth:`sample_peaks_compiled`): the peaks
        #: mirrored in an array (force, |a|, |a|²) the kernels update, and views captured once.
        #: (force, |a|, |a|², the rebound's |a|²): the last is the settling vehicles' peak.
        self._peaks = np.zeros(4)
        self._no_lin = np.zeros((0, 3), dtype=np.int64)  # the kernels' acceleration read skipped
        self._qacc, self._qvel, self._xpos = data.qacc, data.qvel, data.xpos
        self._vel_prev_a = np.zeros(3 * n)
        self._window = np.zeros(1)  # peak_window_accel_mps2, for update_reads
        self._loads_flat = self.wheel_loads_n.reshape(-1)  # a view
        self.reset()

    def _init_vehicle_contacts(self, vehicles: Sequence[Any]) -> None:
        """geom id → vehicle index for the fenders (−1 for other geoms): their contacts with each
        other are the vehicle–vehicle contacts; and the reach within which two
        vehicles may touch (twice the largest hull half-diagonal plus the largest pair margin)."""
        m = self.model
        self._n_veh = len(vehicles)
        self._fender_of = np.full(m.ngeom + 1, -1, dtype=np.int64)
        for i, v in enumerate(vehicles):
            g = int(getattr(v, "fender_geom", -1))
            if g >= 0:
                self._fender_of[g] = i
        self._vv = self._n_veh > 1 and bool((self._fender_of >= 0).any())
        self._bodies = np.array([v.body_id for v in vehicles], dtype=np.int64)
        half = max((math.hypot(*v.hull_half_extents_m[:2]) for v in vehicles), default=0.0)
        self._reach_m = 2.0 * half + (float(m.pair_margin.max()) if m.npair else 0.0) + NEAR_SLACK_M
        self._pairs = [(i, j) for i in range(self._n_veh) for j in range(i + 1, self._n_veh)]
        self._pairs_a = np.array(self._pairs, dtype=np.int64).reshape(-1, 2)  # for update_reads

    def _init_strikes(self, vehicles: Sequence[Any]) -> None:
        """geom id → strike code (:func:`aavsim.physics._kernels.hull_strikes`): the vehicle's
        index for its hull (the chassis' collision geoms but the fender), ``STRIKE_TERRAIN`` for
        the world body's geoms, ``STRIKE_VICTIM`` for a victim's, −1 for every other geom."""
        m = self.model
        self._strike_of = np.full(m.ngeom + 1, -1, dtype=np.int64)
        for g in range(m.ngeom):
            b = int(m.geom_bodyid[g])
            name = str(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or "")
            if b == 0 and (m.geom_contype[g] or m.geom_conaffinity[g]):
                self._strike_of[g] = _kernels.STRIKE_TERRAIN
            elif name.startswith("victim_"):
                self._strike_of[g] = _kernels.STRIKE_VICTIM
        for i, v in enumerate(vehicles):
            for g in getattr(v, "geom_ids", ()):
                if int(m.geom_bodyid[g]) == v.body_id and m.geom_contype[g] and g != getattr(v, "fender_geom", -1):
                    self._strike_of[g] = i

    def reset(self) -> None:
        """Forget the peaks (a new episode)."""
        #: ``peak_accel_mps2`` here is the peak outside collisions (see the module docstring).
        self.peak_force_n, self.peak_body, self.peak_accel_mps2, self._peak_a2 = 0.0, "", 0.0, 0.0
        self.peak_collision_accel_mps2 = 0.0
        self.wheel_loads_n[:] = 0.0
        self.vehicle_contacts, self.peak_vehicle_force_n = 0, 0.0
        self._last_touch: dict[int, float] = {}
        #: The episode's vehicle–vehicle contact events, in the order they began.
        self.vehicle_events: list[VehicleContactEvent] = []
        self._event_of: dict[int, VehicleContactEvent] = {}
        self._near = self._vv
        self.peak_window_accel_mps2 = 0.0
        self._vel_prev = self.data.qvel[self._lin_flat].tolist()
        self._vel_prev_a[:] = self._vel_prev
        self._window[:] = 0.0
        self._peaks[:] = 0.0
        self._touch_t = [-math.inf] * self._n_veh
        self._set_settling(())
        #: Per strike kind: the count, the peak total force (N) and chassis acceleration (m/s²).
        self.strikes = {kind: [0, 0.0, 0.0] for kind in STRIKE_KINDS.values()}
        self._strike_t: dict[tuple[int, int], float] = {}

    def _set_settling(self, vehicles: Sequence[int]) -> None:
        """The vehicles in a collision's rebound (:data:`SETTLE_S`): their accelerations go to the
        rebound peak, the others' to their own dynamics. The index arrays of both are rebuilt
        here (rarely: when a vehicle touches another or its rebound ends)."""
        self._settling = tuple(sorted(vehicles))
        own = [i for i in range(self._n_veh) if i not in self._settling]
        self._own_c = np.ascontiguousarray(self._lin[own]).reshape(-1, 3)
        self._own_flat = self._own_c.ravel()
        self._acc_flat = np.zeros(self._own_flat.size)
        self._acc_buf = self._acc_flat.reshape(-1, 3)  # a view: np.take writes the flat array
        self._settle_lin = np.ascontiguousarray(self._lin[list(self._settling)]).reshape(-1, 3)

    def _rebound(self, a2: FloatArray) -> None:
        """The settling vehicles' squared accelerations ``a2`` into the rebound peak."""
        if a2.size:
            top = float(a2.max())
            if top > self._peaks[3]:
                self._peaks[3] = top

    def _rebound_read(self) -> None:
        """The settling vehicles' accelerations of the last step into the rebound peak."""
        if self._settling:
            acc = self.data.qacc[self._settle_lin]
            self._rebound((acc * acc).sum(axis=1))

    def _end_rebounds(self) -> None:
        """Once per control update: the vehicles whose rebound has ended rejoin their own
        dynamics."""
        if self._settling:
            t = float(self.data.time)
            keep = [i for i in self._settling if t - self._touch_t[i] <= SETTLE_S]
            if len(keep) < len(self._settling):
                self._set_settling(keep)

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
        touching = self._sample_vehicle_contacts() if self._near else _NO_EVENTS
        if touching:
            self._sample_touching(touching)
        else:
            if self._own_c.size:
                acc = d.qacc[self._own_c]
                a = float(np.sqrt((acc * acc).sum(axis=1)).max())
                if a > self.peak_accel_mps2:
                    self.peak_accel_mps2, self._peak_a2 = a, a * a
            self._rebound_read()
        self._read_strikes()
        self.after_update()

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
        self._read_strikes()
        touching = self._sample_vehicle_contacts() if self._near else _NO_EVENTS
        if touching:
            self._sample_touching(touching)
        else:
            self._rebound_read()
            if not self._own_flat.size:
                return
            acc = self._acc_flat
            np.take(d.qacc, self._own_flat, out=acc)
            # The sum over all vehicles bounds each one's |a|²: most steps stop here.
            if acc.dot(acc) > self._peak_a2:
                a2 = float((self._acc_buf * self._acc_buf).sum(axis=1).max())
                if a2 > self._peak_a2:
                    self._peak_a2 = a2
                    self.peak_accel_mps2 = math.sqrt(a2)

    def after_update(self) -> None:
        """The reads made once per control update, after its last physics step (whichever
        :meth:`sample` variant ran, which read the vehicle–vehicle contacts while two vehicles
        may touch): the update-averaged chassis acceleration and whether two vehicles may touch
        within the next update."""
        if self._lin_flat.size:
            self._sample_window()
        if self._vv:
            self._near = self._vehicles_near()
        self._end_rebounds()

    def _read_strikes(self) -> None:
        """The hulls' strikes on the terrain and the victims in the last physics step (the module
        docstring): per vehicle and kind the summed normal force and the chassis' |a|."""
        d = self.data
        ncon = int(d.ncon)
        if not ncon:
            return
        code = self._strike_of[d.contact.geom[:ncon]]
        hull, other = code.max(axis=1), code.min(axis=1)
        rows = np.flatnonzero((hull >= 0) & (other <= _kernels.STRIKE_TERRAIN))
        if not rows.size:
            return
        con = d.contact
        force = d.efc_force[con.efc_address[rows]] if self._elliptic else self.normal_forces()[rows]
        t = float(d.time)
        totals: dict[tuple[int, int], float] = {}
        for r, f in zip(rows.tolist(), force.tolist(), strict=True):
            key = (int(hull[r]), int(other[r]))
            totals[key] = totals.get(key, 0.0) + f
        for (i, kind), f in totals.items():
            entry = self.strikes[STRIKE_KINDS[kind]]
            if t - self._strike_t.get((i, kind), -math.inf) > CONTACT_EVENT_GAP_S:
                entry[0] += 1
            self._strike_t[(i, kind)] = t
            ax, ay, az = (float(x) for x in d.qacc[self._lin[i]])
            entry[1] = max(entry[1], f)
            entry[2] = max(entry[2], math.sqrt(ax * ax + ay * ay + az * az))

    def _sample_touching(self, touching: tuple[VehicleContactEvent, ...]) -> None:
        """The acceleration read of a step in which vehicles touch (``touching``: the events of
        the touching pairs, from :meth:`_sample_vehicle_contacts` before it): each touching
        chassis' |a| to the events of its pairs, the others' to the peak outside collisions (the
        module docstring)."""
        if not self._lin_flat.size:
            return
        acc = self.data.qacc[self._lin]
        a2 = (acc * acc).sum(axis=1)
        for event in touching:
            i, j = event.vehicles
            a = math.sqrt(max(a2[i], a2[j]))
            event.peak_accel_mps2 = max(event.peak_accel_mps2, a)
            self.peak_collision_accel_mps2 = max(self.peak_collision_accel_mps2, a)
        for event in touching:
            a2[list(event.vehicles)] = 0.0
        if self._settling:  # the others in a rebound
            self._rebound(a2[list(self._settling)])
            a2[list(self._settling)] = 0.0
        top = float(a2.max())
        if top > self._peak_a2:
            self._peak_a2 = top
            self.peak_accel_mps2 = math.sqrt(top)
            self._peaks[1], self._peaks[2] = self.peak_accel_mps2, top

    def _sample_window(self) -> None:
        """a_W = |v(t) − v(t − W)| / W of every chassis over the last control update
        (W = ``update_interval_s``), its peak kept: the mean acceleration over the update.
        Plain floats (a few vehicles)."""
        now = self.data.qvel[self._lin_flat].tolist()
        prev, self._vel_prev = self._vel_prev, now
        # Products, not ``** 2``: CPython's float power differs from x·x in the last bit for
        # ~0.07 % of values, and the compiled read (``update_reads``) multiplies.
        diffs = [now[k] - prev[k] for k in range(len(now))]
        dv2 = max(diffs[k] * diffs[k] + diffs[k + 1] * diffs[k + 1] + diffs[k + 2] * diffs[k + 2]
                  for k in range(0, len(now), 3))
        a = math.sqrt(dv2) / self.update_interval_s
        if a > self.peak_window_accel_mps2:
            self.peak_window_accel_mps2 = a

    def _vehicles_near(self) -> bool:
        """Whether two vehicles may touch before the next control update: their distance in the
        horizontal plane, less twice their relative travel over an update, within the reach
        (:meth:`_init_vehicle_contacts`). Only then are the contacts read after every step.
        Plain floats (a few vehicles)."""
        pos = self.data.xpos[self._bodies].tolist()
        vel = self._vel_prev  # the chassis velocities of this update (:meth:`_sample_window`)
        travel = 2.0 * self.update_interval_s
        for i, j in self._pairs:
            (xi, yi, _), (xj, yj, _) = pos[i], pos[j]
            dvx, dvy = vel[3 * i] - vel[3 * j], vel[3 * i + 1] - vel[3 * j + 1]
            if math.hypot(xi - xj, yi - yj) - travel * math.hypot(dvx, dvy) < self._reach_m:
                return True
        return False

    def _sample_vehicle_contacts(self) -> tuple[VehicleContactEvent, ...]:
        """Vehicle–vehicle contacts of the last step: an event is counted when a pair of vehicles
        touches after at least ``CONTACT_EVENT_GAP_S`` apart (a bump, not every flicker of a
        resting contact) and recorded (:attr:`vehicle_events`: its closing speed at the first
        touch, its peak force); the largest total normal force between two vehicles (the sum
        over the pair's contact points) is kept.

        Returns:
            The events of the pairs that touch in this step.
        """
        d = self.data
        ncon = int(d.ncon)
        if not ncon:
            return _NO_EVENTS
        con = d.contact
        hv = self._fender_of[con.geom[:ncon]]
        rows = np.flatnonzero(hv.min(axis=1) >= 0)
        if not rows.size:
            return _NO_EVENTS
        pair = np.sort(hv[rows], axis=1)
        keys = pair[:, 0] * self._n_veh + pair[:, 1]
        force = np.bincount(keys, d.efc_force[con.efc_address[rows]] if self._elliptic
                            else self.normal_forces()[rows])
        self.peak_vehicle_force_n = max(self.peak_vehicle_force_n, float(force.max()))
        t = float(d.time)
        events = []
        for key in set(keys.tolist()):
            if t - self._last_touch.get(key, -math.inf) > CONTACT_EVENT_GAP_S:
                self.vehicle_contacts += 1
                self._event_of[key] = self._new_event(t, divmod(key, self._n_veh))
            self._last_touch[key] = t
            self._touch_t[key // self._n_veh] = self._touch_t[key % self._n_veh] = t
            event = self._event_of[key]
            event.peak_force_n = max(event.peak_force_n, float(force[key]))
            events.append(event)
        touched = {i for e in events for i in e.vehicles}
        if not touched <= set(self._settling):
            self._set_settling(sorted(touched.union(self._settling)))
        return tuple(events)

    def _touching_compiled(self) -> tuple[VehicleContactEvent, ...]:
        """:meth:`_sample_vehicle_contacts` after the compiled test
        (:func:`aavsim.physics._kernels.fenders_touch`) says some fenders touch: most steps in
        which two vehicles are near have no such contact, and stop at the test."""
        d = self.data
        if not _kernels.fenders_touch(d.contact.geom, d.ncon, self._fender_of):
            return _NO_EVENTS
        return self._sample_vehicle_contacts()

    def _new_event(self, t: float, pair: tuple[int, int]) -> VehicleContactEvent:
        """Open and record the event of ``pair`` touching at ``t``."""
        i, j = pair
        gap = self.data.xpos[self._bodies[j]] - self.data.xpos[self._bodies[i]]
        rel = self.data.qvel[self._lin[i]] - self.data.qvel[self._lin[j]]
        event = VehicleContactEvent(t, (i, j), float(rel @ gap / np.linalg.norm(gap)), 0.0, 0.0)
        self.vehicle_events.append(event)
        return event

    def sample_compiled(self) -> None:
        """:meth:`sample` by one compiled call (:func:`aavsim.physics._kernels.contact_loads`,
        the same values); the pyramidal cone takes :meth:`sample`."""
        if not self._elliptic:
            self.sample()
            return
        d = self.data
        con = d.contact
        touching = self._touching_compiled() if self._near else _NO_EVENTS
        k, accel = _kernels.contact_loads(d.efc_force, con.efc_address, con.geom, d.ncon, self._slot,
                                          self._loads_flat, self._qacc,
                                          self._no_lin if touching else self._own_c,
                                          self._no_lin if touching else self._settle_lin, self._peaks)
        if k >= 0:
            self.peak_force_n = float(self._peaks[0])
            self.peak_body = self._body_name(int(con.geom[k, 0]), int(con.geom[k, 1]))
        if accel:
            self.peak_accel_mps2, self._peak_a2 = float(self._peaks[1]), float(self._peaks[2])
        if touching:
            self._sample_touching(touching)
        self._strikes_compiled()
        self._after_update_compiled()

    def _after_update_compiled(self) -> None:
        """:meth:`after_update` by one compiled call (:func:`aavsim.physics._kernels.update_reads`,
        the same values)."""
        near = _kernels.update_reads(self._qvel, self._lin_flat, self._vel_prev_a, self._window,
                                     self.update_interval_s, self._xpos, self._bodies, self._pairs_a,
                                     self._reach_m)
        self.peak_window_accel_mps2 = float(self._window[0])
        if self._vv:
            self._near = near
        self._end_rebounds()

    def sample_peaks_compiled(self) -> None:
        """:meth:`sample_peaks` by one compiled call (:func:`aavsim.physics._kernels.step_peaks`;
        the same peaks, the acceleration's exact |a|² read every step instead of after the
        bound); the contacts are read here only when the largest constraint force passes the
        peak. The pyramidal cone takes :meth:`sample_peaks`."""
        if not self._elliptic:
            self.sample_peaks()
            return
        self._step_peaks_with(self._touching_compiled() if self._near else _NO_EVENTS)

    def steps_compiled(self, addresses: NDArray[np.int64], n: int, read_last: bool,
                       planes: tuple[Any, ...], cut: tuple[Any, ...]) -> None:
        """``n`` physics steps and the reads of :meth:`sample_peaks_compiled` after each (but the
        ``n``-th when not ``read_last``) by the compiled loop over the C ``mj_step``
        (:func:`aavsim.physics._kernels.steps_with_peaks`, ``addresses`` from
        :func:`aavsim.physics._rawstep.addresses`): the same reads, bit for bit. The loop returns
        here for a step whose contacts must be read in Python (a new contact-force peak, or
        fenders touching while two vehicles are near) and resumes after it. ``planes``: the
        wheels' ground planes placed before every step (``aavsim.physics.arena.WheelPlanes.args``,
        or ``no_wheel_planes``); ``cut``: the arguments (ctrl, slot, drive, loaded) of
        :func:`aavsim.physics._kernels.cut_unloaded_drive`, made after every step."""
        done = 0
        while done < n:
            k, flags = _kernels.steps_with_peaks(addresses, n - done, read_last, self._qacc, self._own_c,
                                                 self._settle_lin, self._peaks, self._near, self._fender_of,
                                                 self._strike_of, planes, cut)
            done += k
            self._after_compiled_peaks(flags)
            if flags & 4:  # fenders touch (the loop tested it): this step's reads
                self._step_peaks_with(self._sample_vehicle_contacts())
            elif flags & 8:  # a hull strikes (the loop tested it, and read the peaks)
                self._read_strikes()

    def _step_peaks_with(self, touching: tuple[VehicleContactEvent, ...]) -> None:
        """The compiled per-step peak read given the events of the pairs touching in this step:
        their chassis' accelerations go to :meth:`_sample_touching`, not to the kernel's peak."""
        d = self.data
        flags = _kernels.step_peaks(d.efc_force, d.nefc, d.ncon, self._qacc,
                                    self._no_lin if touching else self._own_c,
                                    self._no_lin if touching else self._settle_lin, self._peaks)
        self._after_compiled_peaks(flags)
        if touching:
            self._sample_touching(touching)
        self._strikes_compiled()

    def _strikes_compiled(self) -> None:
        """:meth:`_read_strikes` after the compiled test (:func:`aavsim.physics._kernels.hull_strikes`)
        says a hull touches the terrain or a victim: most steps stop at the test."""
        d = self.data
        if d.ncon and _kernels.hull_strikes(d.contact.geom, d.ncon, self._strike_of):
            self._read_strikes()

    def _after_compiled_peaks(self, flags: int) -> None:
        """After :func:`~aavsim.physics._kernels.step_peaks` (or the steps of
        :func:`~aavsim.physics._kernels.steps_with_peaks`) returned ``flags``: the acceleration
        peak taken from the kernels' array (bit 0), the contacts read when the largest constraint
        force passed the contact-force peak (bit 1; the data is that of the step it did)."""
        if flags & 1:
            self.peak_accel_mps2, self._peak_a2 = float(self._peaks[1]), float(self._peaks[2])
        if flags & 2:
            d = self.data
            con = d.contact
            normal = d.efc_force[con.efc_address[:d.ncon]]
            if normal.max() > self.peak_force_n:
                k = int(normal.argmax())
                self.peak_force_n = float(normal[k])
                self._peaks[0] = self.peak_force_n
                self.peak_body = self._body_name(int(con.geom1[k]), int(con.geom2[k]))

    def _body_name(self, g1: int, g2: int) -> str:
        """Name of the contact's body that is not the world (terrain) body or a wheel's ground
        plane (a mocap body)."""
        m = self.model
        b1, b2 = int(m.geom_bodyid[g1]), int(m.geom_bodyid[g2])
        b = b2 if b1 == 0 or int(m.body_mocapid[b1]) >= 0 else b1  # a wheel's ground plane is terrain
        return str(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or f"body {b}")

    def diagnostics(self) -> dict[str, Any]:
        """``{"peak_contact_force_N", "peak_contact_body", "peak_accel_mps2",
        "peak_accel_no_collision_mps2", ..., "terrain_strikes", "peak_terrain_strike_force_N",
        "peak_terrain_strike_accel_mps2", "victim_strikes", ..., "warnings", "timestep_s"}`` (see
        :meth:`aavsim.physics.MujocoTruth.diagnostics`)."""
        warnings = {mujoco.mjtWarning(i).name: int(w.number)
                    for i, w in enumerate(self.data.warning) if w.number}
        return {"peak_contact_force_N": self.peak_force_n, "peak_contact_body": self.peak_body,
                "peak_accel_mps2": max(self.peak_accel_mps2, self.peak_collision_accel_mps2,
                                       math.sqrt(float(self._peaks[3]))),
                "peak_accel_no_collision_mps2": self.peak_accel_mps2,
                "peak_accel_window_mps2": self.peak_window_accel_mps2,
                "accel_window_s": self.update_interval_s,
                "vehicle_contacts": self.vehicle_contacts,
                "peak_vehicle_contact_force_N": self.peak_vehicle_force_n,
                **{k: v for kind, (n, f, a) in self.strikes.items()
                   for k, v in ((f"{kind}_strikes", n), (f"peak_{kind}_strike_force_N", f),
                                (f"peak_{kind}_strike_accel_mps2", a))},
                "warnings": warnings, "timestep_s": self.timestep_s}


__all__ = ["ContactMonitor", "VehicleContactEvent"]
