"""The C library's ``mj_step`` called from a compiled loop (:func:`aavsim.physics._kernels.steps_with_peaks`).

With the peaks read after every physics step (``diagnostics_every_step``, the default) a control
update of 5 steps is 5 ``mj_step`` calls through the Python bindings and 4 peak reads between
them. The compiled loop makes the same calls, in the same order, from one call: the C function
``mj_step`` of the bindings' own ``libmujoco`` (its address from :mod:`ctypes`) and the same peak
read (:func:`aavsim.physics._kernels.step_peaks`). The results are bit-identical
(``tests/test_rawstep.py``); it saves 6–10 % of the physics' CPU (``benchmarks/physics.py speed``).

While two vehicles are near, the loop also tests after every step whether two fenders touch
(:func:`aavsim.physics._kernels.fenders_touch`) and returns to Python for that step's read of
the touching pairs, as the Python loop does it.

The loop reads ``mjData`` fields the bindings expose only as Python attributes: ``ncon``,
``nefc`` and the ``efc_force`` and ``contact`` pointers (both move in the arena from step to
step), and the contacts' ``geom``. Their byte offsets come from the bindings' own views
(``timer``, the last array before the counters; ``energy``, the last field before the pointers;
``contact.geom`` and its stride) and the field order of :mod:`mujoco.introspect`;
:func:`layout` checks them, once per process, against the bindings' values (the counters, the
pointers and a contact's geoms) on a probe model with a contact, and the MuJoCo world uses the
loop only when they agree. On another MuJoCo build whose layout differs, the check fails
and the Python loop runs (the same results, slower).

The loop releases the GIL while it runs (``nogil``), as the bindings do around ``mj_step``. What
the bindings add that is not on this path: turning a MuJoCo *error* (``mju_error``, e.g. an
arena overflow) into a Python exception. MuJoCo warnings
(``mju_warning``: unstable state, contact or constraint buffer full) are unaffected: they are
counted in ``mjData.warning`` and logged as before, and the MuJoCo world's check after every
update ends the episode on them. An error would end the process instead of raising: the arena's
contacts are bounded by its geom pairs and its arena (16 MB) is ~340× its peak use (Scenario III), so none is
expected.
"""

from __future__ import annotations

import ctypes
import functools
import glob
import os
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

#: Index of each value in the address array the compiled loop takes: the function, the model,
#: the data; the offsets in ``mjData`` of ``ncon``, ``nefc``, the ``efc_force`` and ``contact``
#: pointers; the offset of ``geom`` in ``mjContact`` and its size (bytes); the offset of
#: ``efc_address`` in ``mjContact`` (the per-update reads of
#: :func:`aavsim.physics._kernels.period_updates`).
FN, MODEL, DATA, OFF_NCON, OFF_NEFC, OFF_EFC_FORCE, OFF_CONTACT, CON_GEOM, CON_SIZE, CON_EFC = range(10)


def _mj_step_address() -> int:
    """Address of the C function ``mj_step`` in the library the bindings loaded (0: not found)."""
    here = os.path.dirname(mujoco.__file__)
    paths = glob.glob(os.path.join(here, "libmujoco.so*")) + glob.glob(os.path.join(here, "libmujoco*.dylib"))
    for path in sorted(paths):
        try:
            return int(ctypes.cast(ctypes.CDLL(path).mj_step, ctypes.c_void_p).value or 0)
        except (OSError, AttributeError):
            continue
    return 0


def _offsets(data: Any) -> tuple[int, int, int, int] | None:
    """Byte offsets of ``ncon``, ``nefc`` and the ``efc_force`` and ``contact`` pointers in
    ``mjData`` (None: the introspected layout is not the one expected)."""
    try:  # a build without the introspection tables, or with tables of another shape: None
        from mujoco.introspect import structs

        fields = [f.name for f in structs.STRUCTS["mjData"].fields]
        types = [str(f.type) for f in structs.STRUCTS["mjData"].fields]
        i_ncon, i_nefc = fields.index("ncon"), fields.index("nefc")
        i_buf, i_efc, i_con = fields.index("buffer"), fields.index("efc_force"), fields.index("contact")
        i_timer, i_energy = fields.index("timer"), fields.index("energy")
    except (ImportError, AttributeError, KeyError, ValueError):
        return None
    # The counters follow the timers, all int; the pointers follow the energy, all pointers.
    if (i_ncon != i_timer + 1 or any(t != "int" for t in types[i_ncon:i_nefc + 1])
            or i_buf != i_energy + 1 or any(not t.endswith("*") for t in types[i_buf:max(i_efc, i_con) + 1])):
        return None
    base = data._address
    timer = data.timer.duration
    ncon = timer.ctypes.data - base + timer.strides[0] * len(data.timer)
    pointers = data.energy.ctypes.data - base + data.energy.nbytes
    size = ctypes.sizeof(ctypes.c_void_p)
    return ncon, ncon + 4 * (i_nefc - i_ncon), pointers + size * (i_efc - i_buf), pointers + size * (i_con - i_buf)


#: A sphere resting on a plane: one contact and its constraints, to check the offsets on.
_PROBE_XML = """<mujoco><worldbody><geom type="plane" size="1 1 0.1"/>
<body pos="0 0 0.099"><freejoint/><geom type="sphere" size="0.1"/></body></worldbody></mujoco>"""


@functools.cache
def layout() -> tuple[int, ...] | None:
    """The address array's values but the model and the data (see :data:`FN`), checked on a
    probe model against the bindings' values; None when the C function is not found or the
    offsets do not read the bindings' values (then the Python loop runs). Once per process:
    ``mjData``'s layout does not depend on the model."""
    fn = _mj_step_address()
    m = mujoco.MjModel.from_xml_string(_PROBE_XML)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    offs = _offsets(d)
    if not fn or offs is None or d.ncon == 0 or d.nefc == 0:
        return None
    base = d._address
    con = d.contact
    con_geom, con_size = con.geom.ctypes.data - con.dist.ctypes.data, con.dist.strides[0]
    con_efc = con.efc_address.ctypes.data - con.dist.ctypes.data
    ok = (ctypes.c_int.from_address(base + offs[0]).value == d.ncon
          and ctypes.c_int.from_address(base + offs[1]).value == d.nefc
          and ctypes.c_void_p.from_address(base + offs[2]).value == d.efc_force.ctypes.data
          and ctypes.c_void_p.from_address(base + offs[3]).value == con.dist.ctypes.data
          and con.geom.dtype == np.int32 and con.geom.strides == (con_size, 4)
          and ctypes.c_int.from_address(con.dist.ctypes.data + con_geom + 4).value == int(con.geom[0, 1])
          and con.efc_address.dtype == np.int32 and con.efc_address.strides == (con_size,)
          and ctypes.c_int.from_address(con.dist.ctypes.data + con_efc).value == int(con.efc_address[0]))
    return (fn, *offs, con_geom, con_size, con_efc) if ok else None


def addresses(model: Any, data: Any) -> NDArray[np.int64] | None:
    """The (10,) int64 address array of :func:`aavsim.physics._kernels.steps_with_peaks` for
    ``model`` and ``data`` (see :data:`FN`), or None (see :func:`layout`)."""
    lay = layout()
    if lay is None:
        return None
    return np.array([lay[0], model._address, data._address, *lay[1:]], dtype=np.int64)


__all__ = ["addresses", "layout"]
