"""The stop margin in words: its sentence and the table of what the stop constraint costs.

A stop of the controller brakes the body in ``stability.braking_time_s``; its zero-moment
point's margin is the stop margin (:mod:`quadcrawl.stability.margins`). The margins report
(:mod:`quadcrawl.reports.margins`) and the margins section of ``quadcrawl report``
(:mod:`quadcrawl.reports.check_stages`) both say it with :func:`stop_sentence` and
:func:`stop_cost_table`, from a margins summary
(:meth:`~quadcrawl.stability.margins_case.MarginsCase.summary`). No figures are imported
here, so the report's stages can use it without drawing.
"""

from __future__ import annotations

from typing import Any

from quadcrawl.reports.page import Table
from quadcrawl.schema import quantity


def _mm(value: float) -> str:
    return quantity(value, "mm", ".1f", 1e3)


def _cost_row(name: str, costs: dict[str, Any] | None, error: str | None) -> tuple[str, ...]:
    if costs is None:
        return (name, "no such sway exists", "", "", "", error or "")
    ax, ay = costs["sway_amplitude_m"]
    return (name, f"{1e3 * ax:.0f} x {1e3 * ay:.0f} mm", f"{costs['peak_sway_speed_m_s']:.3f}",
            _mm(costs["min_static_margin_m"]), _mm(costs["min_zmp_margin_m"]),
            _mm(costs["min_stop_margin_m"]))


def stop_sentence(summary: dict[str, Any]) -> str | None:
    """What the stop margin is and how much of it the walked gait keeps (``None``: none)."""
    stop = summary.get("min_stop_margin_m")
    if stop is None:
        return None
    required = summary["required_margin_m"]
    braking = summary["braking_time_s"]
    kept = ("kept by the sway: `stability.stoppable = true`" if summary["stoppable"]
            else "not asked of the sway: `stability.stoppable = false`")
    return (f"Stop margin: a stop of the controller begun at any instant brakes the body "
            f"to rest in {braking:g} s (`stability.braking_time_s`), so its cart-table "
            f"zero-moment point leads the centre of mass by `(c_z / g) / {braking:g} s` "
            f"times its velocity. Its smallest margin to the polygon of the feet that stay "
            f"is {_mm(stop)}{' (outside it)' if stop < 0 else ''}: required "
            f"{_mm(required)}, {kept}.")


def stop_cost_table(summary: dict[str, Any]) -> tuple[str, Table] | None:
    """The plain and the stoppable sway side by side, and the sentence that introduces it."""
    costs = summary.get("stop_constraint")
    if not costs:
        return None
    kept = "ZMP" if summary.get("judged_margin") == "zmp" else "static"  # --zmp
    rows = (_cost_row(f"plain ({kept} margin only)", costs["plain"], costs["error"]),
            _cost_row("stoppable (and the stop's)", costs["stoppable"], costs["error"]))
    walked = "stoppable" if summary["stoppable"] else "plain"
    text = (f"What the stop constraint costs (the design walks the {walked} sway): the "
            "two sways' size, peak speed and smallest margins (ZMP: the cart-table "
            "zero-moment point of the plan itself, which a faster sway moves):")
    return text, Table(("sway", "amplitude (x by y)", "peak speed [m/s]", "static", "ZMP",
                        "stop"), rows, numeric=(2, 3, 4, 5))


