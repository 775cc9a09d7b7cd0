"""The controllers of the simulation loop: the open-loop plan, FPFC and its ablations.

* ``none``: the planned cylinder lengths and speeds of
  :func:`~quadcrawl.gait.plan.plan_gait`, open loop (the paper's baseline);
* ``fpfc``: the generated FPFC step (:mod:`quadcrawl.control.fpfc`), compiled C by
  default (:func:`quadcrawl.export.load_functions`; without a C compiler the in-process
  CasADi function, with a warning), with contact handling and the attitude law;
* ``contact``: the same step with only the contact logic (early touchdown latch, hole
  search), ``use_attitude = 0``;
* ``attitude``: the same step with only the thresholded attitude law, ``use_contact = 0``;
* ``fpfc-clock``: ``fpfc`` with the design's gait timing set to ``"clock"`` (the gait
  phase follows time, as the paper's; a separate generated step), for comparison with the
  event-driven crawl.

The ablations are the one generated step with parts switched off through its inputs
``use_contact`` and ``use_attitude``, so they cannot drift from ``fpfc``. Every
controller maps the sensors of one tick to 12 cylinder commands and their rates (legs of
:data:`~quadcrawl.design.design.LEGS`, cylinders up, dn, sw), returned as views into
buffers the next tick overwrites.
"""

from __future__ import annotations

import struct
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadcrawl.control.fpfc import INPUT_NAMES, OUTPUT_NAMES, FpfcSettings
from quadcrawl.design.design import LEGS, Design
from quadcrawl.errors import SimulationError
from quadcrawl.gait.crawl import CrawlGait
from quadcrawl.gait.plan import plan_gait
from quadcrawl.kinematics.equations import CYLINDERS
from quadcrawl.mathbackend.operations import FLAG_ON
from quadcrawl.simulation.servo import N_JOINTS
from quadcrawl.stability.design_gait import design_gait

Array = NDArray[np.float64]

#: Controller name -> (use_contact, use_attitude) of the FPFC step; ``None``: the plan.
CONTROLLERS: dict[str, tuple[float, float] | None] = {
    "none": None,
    "fpfc": (1.0, 1.0),
    "contact": (1.0, 0.0),
    "attitude": (0.0, 1.0),
    "fpfc-clock": (1.0, 1.0),
}
#: Controllers that run the design with ``gait.timing = "clock"``.
CLOCK_TIMED: frozenset[str] = frozenset({"fpfc-clock"})

_N = len(LEGS) * len(CYLINDERS)
#: Joints driven by a cylinder, first in each leg's ``JOINTS`` (abduction, hip, knee).
_CYLINDER_JOINTS = len(CYLINDERS)
#: The force scales of a tick with every leg at full force.
_FULL_FORCE = (1.0,) * len(LEGS)


def check_controller(name: str) -> str:
    """Return ``name`` if it is a known controller.

    Raises:
        SimulationError: It is not one of :data:`CONTROLLERS`.
    """
    if name not in CONTROLLERS:
        raise SimulationError(f"unknown controller {name!r}: expected one of "
                              f"{', '.join(CONTROLLERS)}")
    return name


def _fpfc_functions(design: Design, compiled: bool) -> Any:
    """A new FPFC function set of ``design`` with its own buffers (the C from the cache)."""
    from quadcrawl.export import CasadiFunctions, load_functions
    from quadcrawl.export.codegen import model_of

    gait = design_gait(design)
    if not compiled:
        return CasadiFunctions(model_of(design, FpfcSettings(), gait))
    return load_functions(design, settings=FpfcSettings(), gait=gait)


class Controller:
    """One controller of the loop.

    Attributes:
        name: Its name in :data:`CONTROLLERS`.
        backend: What computes the commands: ``"plan"``, ``"c"``, ``"casadi"``.
        attitude_active: 1.0 while the attitude law acts (the last tick), else 0.0.
    """

    name = ""
    backend = ""
    attitude_active = 0.0
    #: 1.0 while the gait phase holds (the last tick; event-driven timing), else 0.0.
    stalled = 0.0
    #: Holds longer than ``design.fpfc.stall_timeout_s`` so far.
    stall_timeouts = 0
    #: Share of each joint motor's torque limit the controller allows (the last tick; 16
    #: entries, joints of ``JOINTS`` per leg of ``LEGS``): the FPFC's ``<leg>_force_scale``
    #: on the three cylinder joints, 1 on the ankle. The plan runs at full force.
    force_scale = np.ones(N_JOINTS)

    def scale_limits(self, limits: list[float]) -> list[float]:
        """The 16 motor torque limits [N m] times :attr:`force_scale` (a list, in place)."""
        for joint, scale in enumerate(self.force_scale.tolist()):
            limits[joint] *= scale
        return limits
    @property
    def gait_time(self) -> float:
        """The plan's time [s] the last tick followed (held while the gait phase waits)."""
        return 0.0

    def start(self) -> None:
        """Reset the controller's state to the start of the gait (t = 0)."""

    def step(self, k: int, t: float, roll: float, pitch: float, forces: list[float],
             lengths: Array) -> tuple[Array, Array]:
        """Return commands [m] and rates [m/s] (12 each) for tick ``k`` at time ``t`` [s].

        Args:
            k: Tick index since the start of the gait.
            t: Gait time [s].
            roll: Measured body roll [rad] (REP-103).
            pitch: Measured body pitch [rad] (REP-103).
            forces: Foot normal forces [N], legs of ``LEGS``.
            lengths: Measured cylinder lengths [m] (12).
        """
        raise NotImplementedError


class PlanController(Controller):
    """The planned cylinder trajectories, open loop (``none``).

    Args:
        design: The robot.
        gait: The gait to follow.
        duration: Length of the plan [s].
        rate: Tick rate [Hz].
    """

    name = "none"
    backend = "plan"

    def __init__(self, design: Design, gait: CrawlGait, duration: float, rate: float):
        plan = plan_gait(design, gait, rate=rate, duration=duration)
        self._lengths = np.ascontiguousarray(plan.cylinder_lengths.reshape(-1, _N))
        self._rates = np.ascontiguousarray(plan.cylinder_speeds.reshape(-1, _N))
        self._t = 0.0

    @property
    def gait_time(self) -> float:  # noqa: D102
        return self._t

    def scale_limits(self, limits: list[float]) -> list[float]:
        """The limits as they are: the plan runs at full force."""
        return limits

    def step(self, k: int, t: float, roll: float, pitch: float, forces: list[float],
             lengths: Array) -> tuple[Array, Array]:
        """Return the planned lengths [m] and speeds [m/s] of tick ``k`` (sensors unused)."""
        self._t = t
        k = min(k, self._lengths.shape[0] - 1)
        return self._lengths[k], self._rates[k]


class GeneratedFpfcController(Controller):
    """The generated FPFC step, called every tick (``fpfc``, ``contact``, ``attitude``).

    Args:
        design: The robot.
        name: ``"fpfc"``, ``"contact"`` or ``"attitude"``.
        compiled: Use the compiled C (``False``: the in-process CasADi function).
    """

    def __init__(self, design: Design, name: str, compiled: bool = True):
        flags = CONTROLLERS[check_controller(name)]
        if flags is None:
            raise SimulationError(f"controller {name!r} is not an FPFC variant")
        self.name = name
        if name in CLOCK_TIMED:
            design = replace(design, gait=replace(design.gait, timing="clock"))
        self._functions = _fpfc_functions(design, compiled)
        self.backend = self._functions.backend  # load_functions warned if not "c"
        # the function set's own vectors, written and read in place every tick
        self._state, self._u, self._out = self._functions.fpfc_buffers()
        index = {n: i for i, n in enumerate(INPUT_NAMES)}
        self._u[:] = 0.0
        self._u[index["use_contact"]], self._u[index["use_attitude"]] = flags
        # the tick's inputs t, roll, pitch and the foot forces are consecutive, as are its
        # outputs from attitude_active to stall_timeout: one struct call writes, one reads
        # them, on ctypes aliases of the vectors (no NumPy conversions, once per tick)
        sensed = ("t", "roll", "pitch", *(f"{leg}_force" for leg in LEGS))
        if [index[n] for n in sensed] != list(range(index["t"], index["t"] + len(sensed))):
            raise SimulationError("the FPFC inputs t, roll, pitch and the foot forces are "
                                  "expected consecutive")
        self._sensed_at = self._u.itemsize * index["t"]  # byte offsets
        self._pack_sensed = struct.Struct(f"{len(sensed)}d").pack_into
        self._u_c = np.ctypeslib.as_ctypes(self._u)
        self._out_c = np.ctypeslib.as_ctypes(self._out)
        first, last = f"{LEGS[0]}_{CYLINDERS[0]}", f"{LEGS[-1]}_{CYLINDERS[-1]}"
        self._lengths = self._u[index[first]:index[last] + 1]
        out = {n: i for i, n in enumerate(OUTPUT_NAMES)}
        self._commands = self._out[out[f"{first}_cmd"]:out[f"{last}_cmd"] + 1]
        self._rates = self._out[out[f"{first}_rate"]:out[f"{last}_rate"] + 1]
        self._scale_slots = slice(out[f"{LEGS[0]}_force_scale"],
                                  out[f"{LEGS[-1]}_force_scale"] + 1)
        self._gait_time = out["gait_time"]
        read = ("attitude_active", "stalled", "stall_timeout")
        self._flags_at = out[read[0]]
        self._flags_offset = self._out.itemsize * self._flags_at
        span = out[read[-1]] + 1 - self._flags_at
        self._unpack_flags = struct.Struct(f"{span}d").unpack_from
        self._active, self._stalled, self._timeout = (out[n] - self._flags_at for n in read)
        self._scales_in_flags = slice(self._scale_slots.start - self._flags_at,
                                      self._scale_slots.stop - self._flags_at)
        if not 0 <= self._scales_in_flags.start < self._scales_in_flags.stop <= span:
            raise SimulationError("the FPFC outputs <leg>_force_scale are expected between "
                                  "attitude_active and stall_timeout")
        self._scales: tuple[float, ...] = (1.0,) * len(LEGS)
        self.stall_timeouts = 0
        self._ticked = False  # no tick since start(): full force
        self._state[:] = self._functions.fpfc_initial_state(0.0)
        self._timed_out = 0.0

    @property
    def force_scale(self) -> Array:  # type: ignore[override]
        """The last tick's share of each joint motor's torque limit (see :class:`Controller`)."""
        scale = np.ones(N_JOINTS)
        if self._ticked:
            scale.reshape(len(LEGS), -1)[:, :_CYLINDER_JOINTS] = self._out[self._scale_slots,
                                                                           None]
        return scale

    def scale_limits(self, limits: list[float]) -> list[float]:
        """The limits times the last tick's ``<leg>_force_scale`` on the cylinder joints.

        Only a leg whose scale is not 1 (the swinging one) is multiplied: ``x * 1.0 == x``,
        so the result is the product with :attr:`force_scale`, bit for bit.
        """
        if not self._ticked or self._scales == _FULL_FORCE:
            return limits
        per_leg = N_JOINTS // len(LEGS)
        for leg, scale in enumerate(self._scales):
            if scale != 1.0:
                for joint in range(leg * per_leg, leg * per_leg + _CYLINDER_JOINTS):
                    limits[joint] *= scale
        return limits

    @property
    def gait_time(self) -> float:  # noqa: D102
        return float(self._out[self._gait_time])

    def start(self) -> None:  # noqa: D102
        self._state[:] = self._functions.fpfc_initial_state(0.0)
        self.attitude_active = 0.0
        self.stalled = 0.0
        self.stall_timeouts = 0
        self._timed_out = 0.0
        self._ticked = False

    def step(self, k: int, t: float, roll: float, pitch: float, forces: list[float],
             lengths: Array) -> tuple[Array, Array]:
        """Run one FPFC tick on the sensors; return its commands [m] and rates [m/s]."""
        self._pack_sensed(self._u_c, self._sensed_at, t, roll, pitch, *forces)
        self._lengths[:] = lengths
        self._functions.fpfc_tick()
        flags = self._unpack_flags(self._out_c, self._flags_offset)
        self.attitude_active = flags[self._active]
        self.stalled = flags[self._stalled]
        self._scales = flags[self._scales_in_flags]
        timeout = flags[self._timeout]
        self.stall_timeouts += int(timeout > FLAG_ON and self._timed_out < FLAG_ON)  # new ones
        self._timed_out = timeout
        self._ticked = True
        return self._commands, self._rates


def make_controller(design: Design, name: str, duration: float, rate: float,
                    compiled: bool = True) -> Controller:
    """Build the controller ``name`` of :data:`CONTROLLERS` for a run.

    Args:
        design: The robot.
        name: The controller.
        duration: Run length [s] (the plan of ``none`` covers it).
        rate: Tick rate [Hz].
        compiled: FPFC as compiled C (default) or as the in-process CasADi function.

    Raises:
        SimulationError: Unknown controller.
        ExportError: Generating or compiling the FPFC failed.
    """
    if CONTROLLERS[check_controller(name)] is None:
        return PlanController(design, design_gait(design), duration + 1.0 / rate, rate)
    return GeneratedFpfcController(design, name, compiled)


def with_sequence(design: Design, sequence: tuple[str, ...]) -> Design:
    """Return ``design`` with another crawl order (e.g. the paper's, for the unstable case)."""
    return replace(design, gait=replace(design.gait, sequence=tuple(sequence)))
