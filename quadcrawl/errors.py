"""The exceptions of quadcrawl.

Every error quadcrawl raises on purpose derives from :class:`QuadcrawlError`, so a caller
can catch them all with one ``except`` clause and the command line can print them as one
line without a traceback.
"""

from __future__ import annotations

import math


class QuadcrawlError(Exception):
    """Base class of every error raised by quadcrawl."""


class LocatedError(QuadcrawlError):
    """An error in an input file, located by the file and a dotted key.

    Attributes:
        source: The file (or a placeholder such as ``"<design>"``) the value came from.
        key: Dotted key of the offending value, e.g. ``"leg.D_up"``, or ``None``.
    """

    default_source = "<input>"

    def __init__(self, message: str, source: str | None = None, key: str | None = None):
        self.source = source if source is not None else self.default_source
        self.key = key
        where = f"{self.source}: {key}: " if key else f"{self.source}: "
        super().__init__(where + message)


class DesignError(LocatedError):
    """A robot design file or value is invalid (``source``, ``key`` as in LocatedError)."""

    default_source = "<design>"


def violation_text(excess: float, unit: str, spec: str = ".6g") -> str:
    """``" by 0.05 m"``, said after "violated", in words where a number would be nonsense.

    NaN means that no amount is known (nothing is said), infinity (or the largest float) an
    amount too large to compute, and zero (or -0) a value on the limit of a strict
    inequality: never "nan", "inf" or "-0" in a message.
    """
    if math.isnan(excess):
        return ""
    if math.isinf(excess) or abs(excess) >= 1.7e308:
        return " by an amount too large to compute"
    text = f"{excess:{spec}}"
    if text in ("0", "-0"):
        return " (the value is on its limit)"
    return f" by {text} {unit}".rstrip()


class WorkspaceError(QuadcrawlError):
    """A foot target or cylinder length lies outside the leg's workspace.

    Attributes:
        condition: Name of the violated condition, e.g. ``"cy_up <= max stroke"``.
        excess: By how much the condition is violated, in the condition's unit; NaN when
            no amount is known (a non-finite input, a wrong shape), infinity when it is too
            large to compute.
        index: Index of the first offending sample in a batch, or ``None``.
    """

    def __init__(self, condition: str, excess: float, unit: str, index: int | None = None,
                 detail: str = ""):
        self.condition = condition
        self.excess = float(excess)
        self.unit = unit
        self.index = index
        at = f" at sample {index}" if index is not None else ""
        extra = f" ({detail})" if detail else ""
        super().__init__(f"outside the workspace{at}: {condition} violated"
                         f"{violation_text(self.excess, unit)}{extra}")


class TrajectoryError(QuadcrawlError):
    """A trajectory or gait cannot be built from the given constraints or settings."""


class NoSwayError(TrajectoryError):
    """No body sway can keep the required static margin: a verdict on the design.

    Raised for a design whose supports or workspace cannot hold the margin (not for bad
    input); ``quadcrawl margins`` reports it as NOT STABLE (exit 1).
    """


class FeasibilityError(QuadcrawlError):
    """A plan exceeds a limit of the design (stroke, speed, force, workspace)."""


class ExportError(QuadcrawlError):
    """Code generation, compilation or loading of generated code failed."""


class SimulationError(QuadcrawlError):
    """A simulation could not be set up (bad terrain file, missing model, ...)."""


class TerrainError(LocatedError, SimulationError):
    """A terrain file or entry is invalid, e.g. ``hump[1].height`` (a SimulationError)."""

    default_source = "<terrain>"


class StudyError(LocatedError):
    """A study (parameter sweep) description is invalid, e.g. ``parameters.fpfc.delta1``."""

    default_source = "<study>"


class OptimisationError(QuadcrawlError):
    """A design optimisation has no feasible answer or its answer failed the recheck."""


class ArgumentError(QuadcrawlError, ValueError):
    """A value given to a public function is outside the range the command line allows."""


class Interrupted(KeyboardInterrupt):
    """The user stopped the work: Ctrl-C (SIGINT) or SIGTERM, never a verdict on a design.

    Attributes:
        signum: The signal number (``signal.SIGINT`` = 2, ``signal.SIGTERM`` = 15).
    """

    def __init__(self, signum: int = 2):
        self.signum = int(signum)
        names = {2: "SIGINT", 15: "SIGTERM"}
        super().__init__(f"signal {names.get(self.signum, self.signum)}")


_SIGNALLED: list[int] = []  # signals seen by the handler of the command line


def note_signal(signum: int) -> None:
    """Remember that ``signum`` arrived (a solver may swallow the KeyboardInterrupt)."""
    _SIGNALLED.append(int(signum))


def raise_if_interrupted(status: str = "") -> None:
    """Raise :class:`Interrupted` if a signal arrived or a solver says the user stopped it.

    Called after every solver call: IPOPT (through CasADi) turns the KeyboardInterrupt of
    Ctrl-C into a failed solve (``NonIpopt_Exception_Thrown``, ``User_Requested_Stop``),
    which must not read as "no solution".
    """
    if _SIGNALLED:
        raise Interrupted(_SIGNALLED[-1])
    if status == "User_Requested_Stop":
        raise Interrupted()
