"""The simulation loop: a design crawls over a terrain in PyBullet with a controller.

:func:`simulate` runs one controller on one terrain and returns a
:class:`SimulationResult`. Each call opens its own PyBullet client (``DIRECT``, or
``GUI`` to watch), uses that client id for every call and disconnects at the end, so many
runs can follow each other in one process or run in parallel worker processes.

One tick (:attr:`SimSettings.rate <quadcrawl.simulation.settings.SimSettings.rate>`,
1 kHz by default; every number of the loop is a field of :class:`SimSettings`):

1. sensors: joint angles and the last motor torques (one ``getJointStates``), foot normal
   forces (one ``getContactPoints``), body roll and pitch (the base orientation);
2. the servo model's ``measure`` (compiled C): cylinder lengths, lever arms, rod forces;
3. the controller (:mod:`quadcrawl.simulation.controllers`): 12 cylinder commands and
   rates; for ``fpfc`` and its ablations the generated, compiled FPFC step;
4. the servo model's ``actuate`` (compiled C): joint velocity targets and torque limits,
   applied with one velocity-motor and one torque ``setJointMotorControlArray``;
5. one physics step.

Before t = 0 the robot settles for ``settle`` s on the plan's first pose. A fall (body
tilt past ``fall_tilt_deg``, the body touching the ground, or the body dropping by
``collapse_drop``) ends the run and is reported in the metrics, never raised.

Metrics (:data:`METRIC_KEYS`, JSON-ready, never NaN): peak and RMS of |roll| and |pitch|
[deg] over the run; ``fell``; ``distance_m``, the body's world x travel; the smallest
static stability margin [m] of the measured centre of mass over the feet on the ground
(loaded or not; sampled at ``series_rate``; ``None`` if at some sample no foot was on
the ground); the largest rod force [N] of the 12 cylinders and the 99th percentile over
the ticks of the largest one; and, sampled at ``series_rate``
(:mod:`~quadcrawl.simulation.loaded_support`): ``support_lost_s``, the time with fewer
than three loaded feet (normal force above ``design.fpfc.contact_force``) or the measured
centre of mass outside their polygon; ``attitude_active_fraction``, the share of the run
the attitude law acts; ``stall_s``, the time the controller's gait phase held (waiting for
a touchdown or a safe lift-off); ``saturated_fraction``, the share of the run with some
cylinder at its force limit or its stroke end. The support measured by the physics
(:mod:`~quadcrawl.simulation.support_metrics`, from every tick's contact forces averaged
over each sample period): ``averaged_support_lost_s`` (``support_lost_s`` with those
means; ``support_lost_s`` keeps its one-tick reading), ``tipping_s``,
``min_cop_margin_m`` (``None`` if no sample had a vertical contact force),
``max_stance_slip_m`` and ``peak_swing_push_n``.

The feet are rigid spheres or compliant rubber pads (``contact``, the design's
``[feet]``); soft ground is a terrain feature (:class:`~quadcrawl.simulation.terrain.Soft`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadcrawl.constants import GRAVITY
from quadcrawl.design.design import LEGS, Design
from quadcrawl.errors import SimulationError
from quadcrawl.export.compiler import compiler_found
from quadcrawl.gait.crawl import CrawlGait
from quadcrawl.kinematics.equations import CYLINDERS
from quadcrawl.kinematics.mirror import legs_kinematics
from quadcrawl.mathbackend.operations import FLAG_ON
from quadcrawl.simulation.controllers import CONTROLLERS, check_controller, make_controller
from quadcrawl.simulation.loaded_support import loaded_support, saturated, support_lost
from quadcrawl.simulation.pybullet_import import check_display, pybullet
from quadcrawl.simulation.robot import (
    TOUCH_DISTANCE,
    SimRobot,
    check_contact,
    euler_roll_pitch,
)
from quadcrawl.simulation.settings import DEFAULT_CONTACT, DEFAULT_SETTINGS, Camera, SimSettings
from quadcrawl.simulation.support_metrics import READINGS, SUPPORT_METRIC_KEYS, support_measures
from quadcrawl.simulation.terrain import Terrain, load_terrain
from quadcrawl.simulation.terrain_builder import build_terrain
from quadcrawl.simulation.valve_servo import make_servo
from quadcrawl.stability.design_gait import design_gait
from quadcrawl.stability.support import static_margin, support_polygon

Array = NDArray[np.float64]

#: Phases of a tick timed by the loop (``info["tick_us"]``): sensor reads, the servo
#: model (measure and actuate), the controller, the actuator calls, recording (samples,
#: frames, progress) and the physics step.
PHASES: tuple[str, ...] = ("sensors", "servo", "controller", "actuators", "record", "physics")

#: The keys of :attr:`SimulationResult.metrics`, in order.
METRIC_KEYS: tuple[str, ...] = (
    "peak_pitch_deg", "peak_roll_deg", "rms_pitch_deg", "rms_roll_deg", "fell", "distance_m",
    "min_static_margin_m", "peak_cylinder_force_n", "p99_cylinder_force_n",
    "support_lost_s", "attitude_active_fraction", "stall_s", "saturated_fraction",
    *SUPPORT_METRIC_KEYS)

_CYLINDER_NAMES = tuple(f"{leg}_{cy}" for leg in LEGS for cy in CYLINDERS)


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """The outcome of one run.

    Attributes:
        controller: The controller's name.
        terrain: The terrain's name.
        duration: The requested duration [s] (the run is shorter after a fall).
        metrics: :data:`METRIC_KEYS` -> float or bool (degrees, metres, newtons).
        series: Time series at ``settings.series_rate`` (read-only arrays, SI units, radians):
            ``t``, ``roll``, ``pitch``, ``body_x/y/z``, ``<leg>_force``, the foot tip
            ``<leg>_x/y/z`` (world), ``<leg>_<cy>``
            (measured length), ``<leg>_<cy>_cmd``, ``<leg>_<cy>_force``,
            ``max_cylinder_force`` (largest |rod force| since the previous sample),
            ``attitude_active``, ``support_feet``, ``static_margin`` (-1 with no
            foot on the ground), ``loaded_feet``, ``support_lost``, ``stalled``,
            ``saturated`` (flags); over each sample period: ``<leg>_load`` (mean normal
            force), ``<leg>_push`` (mean horizontal force), ``cop_x``, ``cop_y``,
            ``cop_margin`` (-1 without pressure), ``tilt_rate`` [rad/s],
            ``averaged_support_lost``, ``tipping``, and ``<leg>_swing`` (the plan's).
        real_time_factor: Simulated time over the loop's wall-clock time.
        info: Further numbers: backends, timings, fall time and reason, saturation.
        frames: Rendered RGB frames (H, W, 3) if requested, with ``info["frame_times"]``.
    """

    controller: str
    terrain: str
    duration: float
    metrics: dict[str, Any]
    series: dict[str, Array] = field(repr=False)
    real_time_factor: float
    info: dict[str, Any] = field(repr=False)
    frames: tuple[NDArray[np.uint8], ...] = field(default=(), repr=False)


def _initial_pose(design: Design, gait: CrawlGait) -> tuple[Array, Array, Array]:
    """Body origin [m], 16 joint angles [rad] and 12 cylinder lengths [m] at t = 0."""
    kinematics = legs_kinematics(design)
    feet = [gait.foot(leg, 0.0, "leg")[0] for leg in LEGS]
    angles = np.concatenate([kinematics[leg].joints(foot, False)
                             for leg, foot in zip(LEGS, feet, strict=True)])
    lengths = np.concatenate([kinematics[leg].ik(foot, False)
                              for leg, foot in zip(LEGS, feet, strict=True)])
    return np.asarray(gait.body(0.0)[0]), angles, lengths


def _connect(gui: bool) -> int:
    if gui:
        check_display()
    client = pybullet.connect(pybullet.GUI if gui else pybullet.DIRECT)
    if client < 0:
        raise SimulationError("PyBullet could not open a " + ("GUI" if gui else "DIRECT")
                              + " client")
    return client


def _setup_physics(client: int, settings: SimSettings) -> None:
    pybullet.setGravity(0.0, 0.0, -GRAVITY, physicsClientId=client)
    pybullet.setPhysicsEngineParameter(fixedTimeStep=1.0 / settings.rate, numSubSteps=0,
                                       numSolverIterations=settings.solver_iterations,
                                       physicsClientId=client)


def frame_scale(height: int, camera: Camera = DEFAULT_SETTINGS.camera) -> float:
    """Pixels per metre of a rendered frame ``height`` px tall, at the camera's target."""
    return height / (2.0 * camera.distance * math.tan(math.radians(camera.fov) / 2.0))


def render_frame(client: int, target: Array, camera: Camera = DEFAULT_SETTINGS.camera
                 ) -> NDArray[np.uint8]:
    """Render the scene around ``target`` [m] with the TinyRenderer (works in DIRECT)."""
    width, height = camera.width, camera.height
    view = pybullet.computeViewMatrixFromYawPitchRoll(
        cameraTargetPosition=[float(target[0]), float(target[1]), camera.target_z],
        distance=camera.distance, yaw=camera.yaw, pitch=camera.pitch, roll=0.0, upAxisIndex=2,
        physicsClientId=client)
    projection = pybullet.computeProjectionMatrixFOV(fov=camera.fov, aspect=width / height,
                                                     nearVal=camera.near, farVal=camera.far,
                                                     physicsClientId=client)
    image = pybullet.getCameraImage(width, height, view, projection,
                                    renderer=pybullet.ER_TINY_RENDERER,
                                    physicsClientId=client)
    rgba = np.asarray(image[2], dtype=np.uint8).reshape(height, width, 4)
    return np.ascontiguousarray(rgba[:, :, :3])


class _SeriesRecorder:
    """Preallocated arrays of one run: every tick for the metrics, decimated for series.

    A sample holds raw readings only (the base pose, the centres of mass of the links, the
    foot tips and contacts); :meth:`ground_truth` turns them into the body origin and the
    static margin after the loop, so a tick does no geometry beyond its sensors.
    """

    def __init__(self, ticks: int, every: int, links: int):
        self.every = every
        samples = ticks // every + 1
        self.roll = np.zeros(ticks)
        self.pitch = np.zeros(ticks)
        self.force = np.zeros((ticks, len(_CYLINDER_NAMES)))
        self.sample = {name: np.zeros(samples) for name in (
            "t", "roll", "pitch", "body_x", "body_y", "body_z", "attitude_active",
            "support_feet", "static_margin", "loaded_feet", "support_lost", "stalled",
            "saturated")}
        self.pose = np.zeros((samples, 7))  # base centre of mass [m], quaternion (x, y, z, w)
        self.centres = np.zeros((samples, 1 + links, 3))
        self.touching = np.zeros((samples, len(LEGS)), dtype=bool)
        self.contact = np.zeros((ticks, READINGS))  # every tick's contact readings
        # the contact points of the ticks not yet in ``contact`` (PyBullet's tuples, cheap
        # to keep): turned into readings once a sample period, not in every tick
        self.pending: list[Any] = []
        self.stored = 0
        self.gait_time = np.zeros(samples)
        self.feet = np.zeros((samples, len(LEGS)))
        self.tips = np.zeros((samples, len(LEGS), 3))
        self.lengths = np.zeros((samples, len(_CYLINDER_NAMES)))
        self.commands = np.zeros((samples, len(_CYLINDER_NAMES)))
        self.count = 0

    def store_contacts(self, robot: SimRobot) -> None:
        """Store the pending ticks' contact readings in :attr:`contact` (once a sample period)."""
        if self.pending:
            end = self.stored + len(self.pending)
            readings = robot.contact_readings
            self.contact[self.stored:end] = [readings(c) for c in self.pending]
            self.stored = end
            self.pending.clear()

    def ground_truth(self, robot: SimRobot, terrain: Terrain, highest: float,
                     no_support: float) -> None:
        """Fill in the body origin, the support feet and the static margin of each sample."""
        radius = robot.design.leg_masses.foot_radius
        sample = self.sample
        for s in range(self.count):
            origin = robot.origin_of(tuple(self.pose[s, :3]), tuple(self.pose[s, 3:]))
            com = robot.mass_centre_of(self.centres[s])[:2]
            margin, support = _margin(self.touching[s].tolist(), self.tips[s], com, radius,
                                      terrain, highest, no_support)
            sample["body_x"][s], sample["body_y"][s], sample["body_z"][s] = origin
            sample["support_feet"][s] = support
            sample["static_margin"][s] = margin

    def loaded_support(self, robot: SimRobot, load: float, force_limits: Array,
                       strokes: tuple[Array, Array], saturation: float) -> None:
        """Fill in each sample's loaded feet, lost support and saturation flags.

        Args:
            robot: The robot (its links' masses give the centre of mass).
            load: Foot force [N] above which a foot carries load.
            force_limits: The 12 cylinders' force limits [N].
            strokes: Their shortest and longest lengths [m].
            saturation: Fraction of a force limit that counts as saturated.
        """
        sample = self.sample
        for s in range(self.count):
            com = robot.mass_centre_of(self.centres[s])
            count, margin = loaded_support(self.tips[s], self.feet[s], com, load)
            sample["loaded_feet"][s] = count
            sample["support_lost"][s] = support_lost(count, margin)
            sample["saturated"][s] = saturated(self.force[s * self.every], force_limits,
                                               self.lengths[s], *strokes, saturation)

    def series(self, ticks: int) -> dict[str, Array]:
        n = self.count
        out = {name: values[:n] for name, values in self.sample.items()}
        for i, leg in enumerate(LEGS):
            out[f"{leg}_force"] = self.feet[:n, i]
            for k, axis in enumerate("xyz"):
                out[f"{leg}_{axis}"] = self.tips[:n, i, k]
        for j, name in enumerate(_CYLINDER_NAMES):
            out[name] = self.lengths[:n, j]
            out[f"{name}_cmd"] = self.commands[:n, j]
            out[f"{name}_force"] = self.force[:ticks][:: self.every][:n, j]
        peaks = np.abs(self.force[:ticks]).max(axis=1) if ticks else np.zeros(0)
        window = np.zeros(n)
        for s in range(n):
            window[s] = peaks[max(0, (s - 1) * self.every + 1): s * self.every + 1].max(
                initial=0.0)
        out["max_cylinder_force"] = window
        series = {}
        for name, values in out.items():
            copy = np.array(values, dtype=float)
            copy.flags.writeable = False
            series[name] = copy
        return series


def _margin(touching: list[bool], tips: Array, com: Array, radius: float, terrain: Terrain,
            highest: float, no_support: float) -> tuple[float, int]:
    """Static margin [m] of the measured COM over the feet on the ground, and their count.

    A foot is on the ground when PyBullet reports it touching, or when its sphere (of
    ``radius`` [m]) is within :data:`~quadcrawl.simulation.robot.TOUCH_DISTANCE`
    of the terrain below it (a stance foot can carry no load for a tick while the rigid
    contacts redistribute it); ``highest`` [m] bounds the terrain, so a foot clearly in
    the air needs no height query; ``no_support`` [m] is the margin without any foot on
    the ground.

    Args:
        touching: Per foot, whether PyBullet reported it touching.
        tips: The foot tips (4, 3) [m].
        com: The centre of mass's x, y [m].
        radius: The foot sphere's radius [m].
        terrain: The ground.
        highest: Height bound of the terrain [m].
        no_support: Margin without support [m].
    """
    feet = [i for i, on in enumerate(touching) if on]
    unsure = [i for i, on in enumerate(touching)
              if not on and tips[i, 2] - radius < highest + TOUCH_DISTANCE]
    if unsure:
        gap = tips[unsure, 2] - radius - terrain.heights(tips[unsure, 0], tips[unsure, 1])
        feet = sorted(feet + [i for i, g in zip(unsure, gap, strict=True)
                              if g < TOUCH_DISTANCE])
    if not feet:
        return no_support, 0
    support = tips[feet, :2]
    polygon = support_polygon(support) if len(feet) >= 3 else support
    return static_margin(polygon, com), len(feet)


def _settle(robot: SimRobot, servo: Any, lengths: Array, client: int,
            settings: SimSettings) -> None:
    servo.inputs["commands"][:] = lengths
    servo.inputs["rates"][:] = 0.0
    for _ in range(round(settings.settle * settings.rate)):
        robot.read_joints(servo.inputs["q"], servo.inputs["torques"])
        servo.measure()
        servo.actuate()
        out = servo.outputs
        robot.apply(out["targets"].tolist(), out["limits"].tolist(),
                    out["reactions"].tolist())
        pybullet.stepSimulation(physicsClientId=client)


def _by_leg(force: Array) -> Array:
    """The run's (ticks, 12) |rod force| [N] as (ticks, leg, cylinder up/dn/sw)."""
    from quadcrawl.hydraulics.variables import NAMES

    shape = (-1, len(LEGS), len(NAMES))
    return force.reshape(shape) if force.size else np.zeros((1, *shape[1:]))


def _peak_and_p99(values: Array) -> dict[str, float]:
    return {"peak_n": float(values.max()), "p99_n": float(np.percentile(values, 99))}


def _cylinder_forces(force: Array) -> dict[str, dict[str, float]]:
    """Peak and 99th-percentile |rod force| [N] per cylinder (up, dn, sw) over the legs.

    ``force`` is the run's (ticks, 12) |rod force|, leg by leg, cylinder by cylinder.
    """
    from quadcrawl.hydraulics.variables import NAMES

    per = _by_leg(force)
    return {name: _peak_and_p99(per[:, :, j].max(axis=1)) for j, name in enumerate(NAMES)}


def _leg_cylinder_forces(force: Array) -> dict[str, dict[str, dict[str, float]]]:
    """Peak and 99th-percentile |rod force| [N] of each leg's cylinders (leg -> up, dn, sw)."""
    from quadcrawl.hydraulics.variables import NAMES

    per = _by_leg(force)
    return {leg: {name: _peak_and_p99(per[:, i, j]) for j, name in enumerate(NAMES)}
            for i, leg in enumerate(LEGS)}


def simulate(design: Design, terrain: Terrain | str, controller: str, duration: float, *,
             seed: int | None = None, gui: bool = False,
             progress: Callable[[float], None] | None = None, frames: int = 0,
             compiled: bool = True, settings: SimSettings = DEFAULT_SETTINGS,
             contact: str = DEFAULT_CONTACT) -> SimulationResult:
    """Run one controller on one terrain.

    Args:
        design: The robot (its gait, with body sway if ``stability.sway``).
        terrain: A :class:`~quadcrawl.simulation.terrain.Terrain`, or a name or TOML path
            for :func:`~quadcrawl.simulation.terrain.load_terrain`.
        controller: ``"none"``, ``"fpfc"``, ``"contact"`` or ``"attitude"``.
        duration: Simulated time after settling [s].
        seed: Seed of a terrain given by name (``rough``, ``random``).
        gui: Open PyBullet's GUI and pace the run to real time.
        progress: Called with the fraction done (0 to 1) about a hundred times.
        frames: Number of frames to render, evenly over the run (TinyRenderer); a run
            that falls adds one at the fall.
        compiled: Run the FPFC and the servo model as compiled C (default).
        settings: Rates, settling, fall detection, solver and camera of the loop.
        contact: The feet's contact model: ``"compliant"`` rubber pads of the design's
            ``[feet]`` or ``"rigid"`` spheres
            (:data:`~quadcrawl.simulation.settings.CONTACTS`; default
            :data:`~quadcrawl.simulation.settings.DEFAULT_CONTACT`).

    Returns:
        The metrics, time series, real-time factor and rendered frames.

    Raises:
        SimulationError: Bad terrain, controller or duration, or PyBullet failed to set up.
        ExportError: Generating or compiling the controller failed.
    """
    started = time.perf_counter()
    check_controller(controller)
    check_contact(contact)
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise SimulationError(f"duration: expected a positive number of seconds, got "
                              f"{duration!r}")
    if isinstance(terrain, str):
        terrain = load_terrain(terrain, seed)
    rate = settings.rate
    ticks = max(1, round(duration * rate))
    gait = design_gait(design)
    body0, angles, lengths0 = _initial_pose(design, gait)
    # one check and one warning for both (each would warn on its own otherwise)
    compiled = compiled and compiler_found(
        "the servo model" if CONTROLLERS[controller] is None else "the FPFC and the servo model")
    control = make_controller(design, controller, duration, rate, compiled)
    servo = make_servo(design, rate, compiled, gait)
    client = _connect(gui)
    try:
        _setup_physics(client, settings)
        build_terrain(terrain, client)
        robot = SimRobot(client, design, body0, angles, contact)
        _settle(robot, servo, lengths0, client, settings)
        servo.start()
        setup = time.perf_counter() - started
        run = _Run(design, terrain, robot, servo, control, client, ticks, gui, progress,
                   frames, settings)
        run.loop()
    finally:
        pybullet.disconnect(physicsClientId=client)
    result = run.result(terrain, controller, float(duration), setup, seed)
    result.info["contact"] = contact
    return result


def _min_margin(margins: Array, support: Array) -> float | None:
    """Smallest static margin [m]; ``None`` if some sample had no foot on the ground."""
    if not margins.size:
        return 0.0
    return None if bool((support < 1).any()) else float(margins.min())


def _sampled_metrics(sample: dict[str, Array], count: int, dt: float) -> dict[str, float]:
    """The metrics of the sampled flags (``dt``: the sampling interval [s])."""
    def flags(name: str) -> Array:
        return sample[name][:count] > FLAG_ON

    def fraction(name: str) -> float:
        return float(flags(name).mean()) if count else 0.0

    return {"support_lost_s": float(flags("support_lost").sum() * dt),
            "attitude_active_fraction": fraction("attitude_active"),
            "stall_s": float(flags("stalled").sum() * dt),
            "saturated_fraction": fraction("saturated")}


class _Run:
    """The state of one run's loop (kept out of :func:`simulate` for readability)."""

    def __init__(self, design: Design, terrain: Terrain, robot: SimRobot, servo: Any,
                 control: Any, client: int, ticks: int, gui: bool,
                 progress: Callable[[float], None] | None, frames: int,
                 settings: SimSettings):
        self.design, self.terrain, self.robot = design, terrain, robot
        self.gait = design_gait(design)  # cached: the run's plan
        self.settings = settings
        self.highest = terrain.top()
        self.servo, self.control = servo, control
        self.client, self.ticks, self.gui, self.progress = client, ticks, gui, progress
        every = max(1, round(settings.rate / settings.series_rate))
        self.recorder = _SeriesRecorder(ticks, every, robot.n_links)
        self.frame_ticks = [round((i + 0.5) * ticks / frames) for i in range(frames)]
        self.frames: list[NDArray[np.uint8]] = []
        self.frame_times: list[float] = []
        self.done = 0
        self.fell = False
        self.fall_reason = ""
        self.x0 = float(robot.body_origin()[0])
        self.x_end = self.x0
        self.z_floor = float(robot.body_origin()[2]) - settings.collapse_drop
        self.cos_fall = math.cos(math.radians(settings.fall_tilt_deg))
        self.wall = 0.0
        self.physics = 0.0
        self.phases = dict.fromkeys(PHASES, 0.0)
        strokes = [c for leg in LEGS for c in design.cylinders_of(leg).as_tuple()]
        self.stroke_low = np.array([c.min for c in strokes])
        self.stroke_high = np.array([c.max for c in strokes])
        self.force_limit = np.array([c.max_force for c in strokes])

    def _fallen(self, position: Any, orientation: Any) -> bool:
        x, y = orientation[0], orientation[1]
        if 1.0 - 2.0 * (x * x + y * y) < self.cos_fall:
            self.fall_reason = f"body tilt past {self.settings.fall_tilt_deg:g} deg"
        elif self.robot.body_contact:
            self.fall_reason = "the body touched the ground"
        elif position[2] < self.z_floor:
            self.fall_reason = f"the body dropped by more than {self.settings.collapse_drop:g} m"
        else:
            return False
        return True

    def loop(self) -> None:
        """Run every tick (or until a fall); time each phase of the tick (:data:`PHASES`)."""
        robot, servo, control, rec = self.robot, self.servo, self.control, self.recorder
        # ctypes aliases of the buffers the tick writes lists or floats into (faster than
        # NumPy's conversions of a list)
        q, torques = (np.ctypeslib.as_ctypes(servo.inputs[n]) for n in ("q", "torques"))
        roll_at, pitch_at = np.ctypeslib.as_ctypes(rec.roll), np.ctypeslib.as_ctypes(rec.pitch)
        commands, rates = servo.inputs["commands"], servo.inputs["rates"]
        out = servo.outputs
        lengths, forces_out = out["lengths"], out["forces"]
        targets, limits, reactions = out["targets"], out["limits"], out["reactions"]
        client, every, dt = self.client, rec.every, 1.0 / self.settings.rate
        camera = self.settings.camera
        report = max(1, self.ticks // 100)
        progress, gui = self.progress, self.gui
        cos_fall, z_floor = self.cos_fall, self.z_floor
        scale_limits = control.scale_limits
        frame_ticks = set(self.frame_ticks)
        step = pybullet.stepSimulation
        pending = rec.pending.append
        read_joints, read_contacts, base_pose = robot.read_joints, robot.read_contacts, \
            robot.base_pose
        measure, control_step, actuate = servo.measure, control.step, servo.actuate
        apply, force_at = robot.apply, rec.force
        clock = time.perf_counter
        sensors = servos = controller = actuators = record = physics = 0.0
        control.start()
        start = clock()
        k = 0
        for k in range(self.ticks):
            t = k * dt
            t0 = clock()
            read_joints(q, torques)
            feet = read_contacts()
            position, orientation = base_pose()
            x, y = orientation[0], orientation[1]
            if (1.0 - 2.0 * (x * x + y * y) < cos_fall or robot.body_contact
                    or position[2] < z_floor) and self._fallen(position, orientation):
                self.fell = True
                if self.frame_ticks:  # show the fall
                    self.frames.append(render_frame(client, robot.body_origin(), camera))
                    self.frame_times.append(t)
                break
            roll, pitch = euler_roll_pitch(orientation)
            t1 = clock()
            measure()
            t2 = clock()
            command, rate = control_step(k, t, roll, pitch, feet, lengths)
            commands[:] = command
            rates[:] = rate
            t3 = clock()
            actuate()
            t4 = clock()
            apply(targets.tolist(), scale_limits(limits.tolist()), reactions.tolist())
            t5 = clock()
            roll_at[k] = roll
            pitch_at[k] = pitch
            force_at[k] = forces_out
            pending(robot.contacts)
            if k % every == 0:
                self._sample(t, roll, pitch, feet, lengths, commands, position, orientation)
            if k in frame_ticks:
                self.frames.append(render_frame(client, robot.body_origin(), camera))
                self.frame_times.append(t)
            if progress is not None and k % report == 0:
                progress(k / self.ticks)
            t6 = clock()
            step(physicsClientId=client)
            t7 = clock()
            sensors += t1 - t0
            servos += t2 - t1 + t4 - t3
            controller += t3 - t2
            actuators += t5 - t4
            record += t6 - t5
            physics += t7 - t6
            if gui:
                time.sleep(max(0.0, start + t + dt - clock()))
        else:
            k = self.ticks
        self.done = k
        rec.store_contacts(robot)
        self.wall = clock() - start
        self.physics = physics
        self.phases = dict(zip(PHASES, (sensors, servos, controller, actuators, record,
                                        physics), strict=True))
        self.x_end = float(robot.body_origin()[0])
        if self.progress is not None:
            self.progress(1.0)

    def _sample(self, t: float, roll: float, pitch: float, feet: list[float],
                lengths: Array, commands: Array, position: Any, orientation: Any) -> None:
        """Record one sample of the series: readings only (see :class:`_SeriesRecorder`)."""
        rec = self.recorder
        s = rec.count
        sample = rec.sample
        sample["t"][s] = t
        sample["roll"][s] = roll
        sample["pitch"][s] = pitch
        sample["attitude_active"][s] = self.control.attitude_active
        sample["stalled"][s] = self.control.stalled
        rec.gait_time[s] = self.control.gait_time
        rec.store_contacts(self.robot)
        rec.pose[s, :3] = position
        rec.pose[s, 3:] = orientation
        self.robot.read_links(position, rec.centres[s], rec.tips[s])
        rec.touching[s] = self.robot.touching
        rec.feet[s] = feet
        rec.lengths[s] = lengths
        rec.commands[s] = commands
        rec.count = s + 1

    def _support(self, n: int, series: dict[str, Array]) -> dict[str, Any]:
        """The support metrics (:mod:`~quadcrawl.simulation.support_metrics`).

        Fills ``series`` with their series, the feet named by leg.
        """
        rec, count = self.recorder, self.recorder.count
        coms = np.array([self.robot.mass_centre_of(c) for c in rec.centres[:count]])
        times = rec.gait_time[:count]
        swing = np.stack([self.gait.phase_of(leg, times)[0] for leg in LEGS], axis=1) \
            if count else np.zeros((0, len(LEGS)), dtype=bool)
        metrics, extra = support_measures(
            rec.contact[:n], rec.roll[:n], rec.pitch[:n], rec.tips[:count], coms, swing,
            rec.every, 1.0 / self.settings.rate, self.design.fpfc.contact_force)
        for name, values in extra.items():
            head, _, tail = name.partition("_")
            key = f"{LEGS[int(head)]}_{tail}" if head.isdigit() else name
            series[key] = values
        for i, leg in enumerate(LEGS):
            series[f"{leg}_swing"] = swing[:, i].astype(float)
        return metrics

    def result(self, terrain: Terrain, controller: str, duration: float, setup: float,
               seed: int | None) -> SimulationResult:
        """Assemble the result (metrics never NaN)."""
        n, rec = self.done, self.recorder
        rec.ground_truth(self.robot, terrain, self.highest, self.settings.no_support_margin)
        rec.loaded_support(self.robot, self.design.fpfc.contact_force, self.force_limit,
                           (self.stroke_low, self.stroke_high), self.settings.saturation)
        roll, pitch = np.degrees(rec.roll[:n]), np.degrees(rec.pitch[:n])
        force = np.abs(rec.force[:n])
        peaks = force.max(axis=1) if n else np.zeros(1)
        margins = rec.sample["static_margin"][: rec.count]
        settings = self.settings
        simulated = n / settings.rate

        def peak(values: Array) -> float:
            return float(np.abs(values).max()) if values.size else 0.0

        def rms(values: Array) -> float:
            return float(np.sqrt(np.mean(values**2))) if values.size else 0.0

        metrics = {
            "peak_pitch_deg": peak(pitch), "peak_roll_deg": peak(roll),
            "rms_pitch_deg": rms(pitch), "rms_roll_deg": rms(roll), "fell": bool(self.fell),
            "distance_m": self.x_end - self.x0,
            "min_static_margin_m": _min_margin(margins, rec.sample["support_feet"][: rec.count]),
            "peak_cylinder_force_n": float(peaks.max()),
            "p99_cylinder_force_n": float(np.percentile(peaks, 99)),
            **_sampled_metrics(rec.sample, rec.count, rec.every / settings.rate),
        }
        extra: dict[str, Array] = {}
        metrics.update(self._support(n, extra))
        limits = self.force_limit  # each leg's own cylinders
        ratio = force / limits if n else np.zeros((1, limits.size))
        info = {
            "controller_backend": self.control.backend, "servo_backend": self.servo.backend,
            "simulated_s": simulated, "ticks": n, "rate_hz": settings.rate,
            "settle_s": settings.settle,
            "setup_s": setup, "loop_wall_s": self.wall, "physics_wall_s": self.physics,
            "physics_fraction": self.physics / self.wall if self.wall > 0 else 0.0,
            "tick_us": {name: 1e6 * value / max(n, 1) for name, value in self.phases.items()},
            "p1_static_margin_m": float(np.percentile(margins, 1)) if margins.size else 0.0,
            "fall_time_s": simulated if self.fell else None,
            "fall_reason": self.fall_reason or None,
            "peak_tilt_deg": max(metrics["peak_pitch_deg"], metrics["peak_roll_deg"]),
            "peak_force_ratio": float(ratio.max()),
            "cylinder_forces_n": _cylinder_forces(force),
            "leg_cylinder_forces_n": _leg_cylinder_forces(force),
            "force_saturation_fraction": float((ratio.max(axis=1) >= settings.saturation).mean()),
            "stall_timeouts": int(self.control.stall_timeouts),
            "frame_times": list(self.frame_times),
            "terrain": terrain.summary(), "seed": seed, "design": self.design.source,
        }
        metrics.update(self.servo.outputs_of_run())
        series = rec.series(n)
        for name, values in self.servo.series(rec.every, rec.count).items():
            series[name] = np.array(values, dtype=float)
            series[name].flags.writeable = False
        rtf = simulated / self.wall if self.wall > 0 else 0.0
        for name, values in extra.items():
            values = np.array(values, dtype=float)
            values.flags.writeable = False
            series[name] = values
        return SimulationResult(controller, terrain.name, duration, metrics,
                                series, rtf, info, tuple(self.frames))
