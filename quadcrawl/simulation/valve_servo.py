r"""The valve servo of the loop (``hydraulics.servo = "valve"``): spools, pressures, one supply.

A drop-in for :class:`~quadcrawl.simulation.servo.ServoFunctions` (the same ``inputs`` and
``outputs``, ``measure`` and ``actuate``), so the loop is the same for both servos:

* ``measure`` reads the cylinder lengths and lever arms (the ideal servo's compiled C) and
  reports the rod forces of the hydraulic circuit (its last tick);
* ``actuate`` turns the controller's commands into spool positions, position error plus
  feed-forward, less a static pressure feedback,
  :math:`u = (\dot c + K (c - y)) / v_{ref} - k_f f / f_{stall}` (:math:`K` the design's
  servo bandwidth, :math:`v_{ref}` the rod speed of a fully open valve at its rated drop,
  :data:`PRESSURE_FEEDBACK` :math:`k_f`), advances
  the circuit one tick (the generated C of :mod:`quadcrawl.export.hydraulics`), and drives
  the joints with the rod forces: by virtual work the up cylinder's torque :math:`a_{up} f_{up}`
  acts on :math:`\gamma_l` and the dn cylinder's :math:`a_{dn} f_{dn}` on
  :math:`\gamma_s = q_1 + q_2`, so the hip gets both and the knee the dn cylinder's; the
  abduction gets :math:`a_{sw} f_{sw}`. Their velocity motors are off (limit 0); the ankle's
  pantograph motor stays as in the ideal servo, half its torque on the knee. These torques
  are computed here, not read back (PyBullet's reported torques are the motors').

The rod speeds are the lengths' backward differences over the tick. Per tick it records the
supply pressure, the pump's flow, power and saturation, the chamber pressures and the
tracking error; :meth:`ValveServo.outputs_of_run` gives the run's numbers.
"""

from __future__ import annotations

import math
import struct
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadcrawl.design.design import LEGS, Design
from quadcrawl.errors import SimulationError
from quadcrawl.export.hydraulics import hydraulic_functions
from quadcrawl.gait.crawl import CrawlGait
from quadcrawl.hydraulics.circuit import MEANS, SUBSTEPS, Circuit
from quadcrawl.hydraulics.recommend import static_pressure
from quadcrawl.hydraulics.sizing import size_hydraulics
from quadcrawl.hydraulics.valve import M3_S_PER_L_MIN
from quadcrawl.kinematics.equations import CYLINDERS
from quadcrawl.simulation.servo import N_LEG_JOINTS, ServoModel, servo_functions

Array = NDArray[np.float64]

#: Static pressure feedback: spool opening per unit of rod force over the stall force. A
#: valve-controlled cylinder under a position loop is stable only if the loop gain stays
#: below twice the damping of the hydraulic resonance, which the valve's and the seals'
#: leakage alone make tiny (the rig oscillates at K = 40 1/s); the feedback acts as a
#: leakage of the load pressure without the oil's loss, at a static error of
#: 0.2 F / F_stall * v_ref / K (0.3 mm at 3 kN on the reference robot).
PRESSURE_FEEDBACK = 0.2
#: Names of the per-run hydraulic outputs (SI; flows in l/min as named).
RUN_OUTPUTS: tuple[str, ...] = ("min_supply_pressure_pa", "mean_pump_flow_l_min",
                                "pump_saturated_fraction", "hydraulic_energy_j",
                                "tracking_rms_m")
_PUMP_FLOW, _PUMP_SAT, _PUMP_POWER = (MEANS.index(n) for n in
                                      ("pump_flow", "pump_saturated", "pump_power"))


class ValveServo:
    """The valve-controlled cylinders of one run on preallocated buffers.

    Attributes:
        backend: ``"c"`` or ``"casadi"`` (the hydraulic step's).
        inputs: As :class:`~quadcrawl.simulation.servo.ServoFunctions`.
        outputs: As :class:`~quadcrawl.simulation.servo.ServoFunctions`.
    """

    def __init__(self, design: Design, rate: float, compiled: bool = True,
                 substeps: int = SUBSTEPS):
        self._geometry = servo_functions(ServoModel.from_design(design), compiled)
        self.inputs, self.outputs = self._geometry.inputs, self._geometry.outputs
        self.circuit = Circuit.from_design(design)
        self._hydraulics = hydraulic_functions(self.circuit, compiled, 1.0 / rate, substeps)
        self.backend = self._hydraulics.backend
        self.dt = 1.0 / rate
        cylinders = [c for leg in LEGS for c in design.cylinders_of(leg).as_tuple()]
        flow = design.hydraulics.valve_rated_flow_l_min * M3_S_PER_L_MIN
        # per cylinder: stroke ends [m], rod speed of a fully open valve [m/s], stall force [N]
        self._cylinders = tuple(zip(
            (c.min for c in cylinders), (c.max for c in cylinders),
            (flow / c.piston_area for c in cylinders),
            (c.piston_area * design.hydraulics.supply_pressure for c in cylinders),
            strict=True))
        self._gain = design.hydraulics.bandwidth
        self._state = self._hydraulics.inputs["state"]
        self._state[:] = self.circuit.initial_state()
        self._previous: tuple[float, ...] = ()  # the last tick's lengths (none before)
        self._error = np.zeros(len(cylinders))
        # The tick works on Python floats, read from and written to the buffers with one
        # struct call per vector: a dozen NumPy calls on 12-vectors cost more, between
        # physics steps that leave NumPy's code out of the caches. Float for float the
        # same operations in the same order as the vectorised law, so the same results.
        cylinder = struct.Struct(f"{len(cylinders)}d")
        self._read, self._write = cylinder.unpack_from, cylinder.pack_into
        state = struct.Struct(f"{self._state.size}d")
        self._read_state, self._write_state = state.unpack_from, state.pack_into
        hydraulic = self._hydraulics.inputs
        self._spool, self._positions = hydraulic["commands"], hydraulic["positions"]
        self._speeds = hydraulic["speeds"]
        out = self._hydraulics.outputs
        self._next_state, self._forces, self._means = out["next_state"], out["forces"], \
            out["means"]
        # (leg, joint) and (leg, cylinder) views of the flat buffers for the joint torques
        joints, per_leg = (len(LEGS), N_LEG_JOINTS), (len(LEGS), len(CYLINDERS))
        self._levers = self.outputs["levers"]
        self._torque = np.zeros(len(cylinders))
        self._cylinder_targets = self.outputs["targets"].reshape(joints)[:, :3]
        self._cylinder_limits = self.outputs["limits"].reshape(joints)[:, :3]
        reactions = self.outputs["reactions"].reshape(joints)
        self._ankle_motor = self.inputs["torques"].reshape(joints)[:, 3]
        self._reactions = tuple(reactions[:, j] for j in range(N_LEG_JOINTS))
        leg_torque = self._torque.reshape(per_leg)
        self._up, self._dn, self._sw = (leg_torque[:, k] for k in range(len(CYLINDERS)))
        self._width = len(MEANS) + 2 * self.circuit.size + 2
        self._pressures = self._state[self.circuit.size:]
        self._columns = (slice(0, len(MEANS)), slice(len(MEANS), self._width - 1))
        self._table = np.zeros((0, self._width))
        self._count = 0
        self._recording = False

    def start(self) -> None:
        """Start recording (the loop calls it after settling)."""
        self._table = np.zeros((4096, self._width))
        self._count = 0
        self._recording = True

    def measure(self) -> None:
        """Lengths and levers from the joint angles; the circuit's rod forces."""
        self._geometry.measure()
        # the rod forces of the last hydraulic tick (zero before the first)
        self._write(self.outputs["forces"], 0, *self._read(self._forces))

    def actuate(self) -> None:
        """Spool commands, one hydraulic tick, joint torques (after :meth:`measure`).

        The spool law of the module docstring, cylinder by cylinder, with the command
        clipped to the stroke.
        """
        read, write = self._read, self._write
        lengths = read(self.outputs["lengths"])
        gain, errors, spools, positions = self._gain, [], [], []
        for command, rate, length, force, (low, high, speed, stall) in zip(
                read(self.inputs["commands"]), read(self.inputs["rates"]), lengths,
                read(self._forces), self._cylinders, strict=True):
            command = low if command < low else command  # np.clip's order, NaN kept
            command = high if command > high else command
            error = command - length
            errors.append(error)
            spools.append((error * gain + rate) / speed - PRESSURE_FEEDBACK * force / stall)
            positions.append(length - low)
        write(self._spool, 0, *spools)
        write(self._positions, 0, *positions)
        if self._previous:
            dt = self.dt
            write(self._speeds, 0, *[(length - previous) / dt for length, previous
                                     in zip(lengths, self._previous, strict=True)])
        self._previous = lengths
        self._hydraulics.step()
        self._write_state(self._state, 0, *self._read_state(self._next_state))
        self._geometry.actuate()
        self._drive()
        if self._recording:
            write(self._error, 0, *errors)
            self._record(self._error)

    def _record(self, error: Array) -> None:
        """One row of the run's table: tick means, pressures, tracking error."""
        if self._count == self._table.shape[0]:
            self._table = np.concatenate((self._table, np.zeros_like(self._table)))
        row = self._table[self._count]
        means, pressures = self._columns
        row[means] = self._means
        row[pressures] = self._pressures
        row[-1] = math.sqrt(float(error.dot(error)) / error.size)
        self._count += 1

    def _drive(self) -> None:
        """Joint torques of the rod forces; the cylinders' velocity motors off.

        By virtual work the up cylinder's torque acts on the hip, the dn cylinder's on
        the hip and the knee, the sw cylinder's on the abduction. The ankle's motor is
        the only one left: half its torque is the pantograph's share on the knee (as in
        the ideal servo); the rest are the cylinders'.
        """
        np.multiply(self._levers, self._forces, out=self._torque)
        self._cylinder_targets[...] = 0.0
        self._cylinder_limits[...] = 0.0
        abduction, hip, knee, ankle = self._reactions
        abduction[...] = self._sw
        np.add(self._up, self._dn, out=hip)
        np.multiply(self._ankle_motor, 0.5, out=knee)
        knee += self._dn
        ankle[...] = 0.0

    def outputs_of_run(self) -> dict[str, float]:
        """The run's :data:`RUN_OUTPUTS` (finite; zeros for a run of no tick)."""
        if not self._count:
            return dict.fromkeys(RUN_OUTPUTS, 0.0)
        table = self._table[:self._count]
        supply = table[:, len(MEANS) + 2 * self.circuit.size]
        return {"min_supply_pressure_pa": float(supply.min()),
                "mean_pump_flow_l_min": float(table[:, _PUMP_FLOW].mean()) / M3_S_PER_L_MIN,
                "pump_saturated_fraction": float(table[:, _PUMP_SAT].mean()),
                "hydraulic_energy_j": float(table[:, _PUMP_POWER].sum() * self.dt),
                "tracking_rms_m": float(np.sqrt(np.mean(table[:, -1] ** 2)))}

    def series(self, every: int, count: int) -> dict[str, Array]:
        """Sampled series: ``supply_pressure`` [Pa], ``pump_flow`` [l/min], chamber pressures."""
        if not self._count:
            return {}
        table = self._table[:self._count][::every][:count]
        n = self.circuit.size
        names = [f"{leg}_{cy}" for leg in LEGS for cy in CYLINDERS]
        out = {"supply_pressure": table[:, len(MEANS) + 2 * n],
               "pump_flow": table[:, _PUMP_FLOW] / M3_S_PER_L_MIN}
        for k, name in enumerate(names):
            out[f"{name}_p_a"] = table[:, len(MEANS) + k]
            out[f"{name}_p_b"] = table[:, len(MEANS) + n + k]
        return out


def check_static_load(design: Design, gait: CrawlGait) -> None:
    """Refuse a supply that cannot hold the robot's quasi-static load along ``gait``.

    Raises:
        SimulationError: ``hydraulics.supply_pressure`` is below the pressure the most
            loaded cylinder needs (naming it and the pressure).
    """
    pressure, cylinder = static_pressure(size_hydraulics(design, gait))
    supply = design.hydraulics.supply_pressure
    if pressure > supply:
        raise SimulationError(
            f"{design.source}: hydraulics.supply_pressure = {supply:.6g} Pa cannot hold the "
            f"robot: cylinder {cylinder} needs {pressure:.6g} Pa for its quasi-static load "
            "along the gait; expected a supply pressure of at least that, or a larger bore")


def make_servo(design: Design, rate: float, compiled: bool = True,
               gait: CrawlGait | None = None) -> Any:
    """The servo of ``design.hydraulics.servo``: the ideal one, or :class:`ValveServo`.

    With the valve servo and a ``gait``, the supply is first checked against the static
    load (:func:`check_static_load`).
    """
    if design.hydraulics.servo == "valve":
        if gait is not None:
            check_static_load(design, gait)
        return ValveServo(design, rate, compiled)
    return servo_functions(ServoModel.from_design(design), compiled)
