"""Figures of a hydraulic sizing, as PNG bytes carrying quadcrawl's marker.

``flow.png``: the pump flow over the period (with its mean) and the hydraulic power;
``force_stroke.png``: each cylinder's rod force against its length, one line per leg,
with the force limits and the stroke ends dashed.
"""

from __future__ import annotations

from quadcrawl.design.design import LEGS
from quadcrawl.hydraulics.flow import L_MIN_PER_M3_S
from quadcrawl.hydraulics.sizing import NAMES, HydraulicSizing
from quadcrawl.reports.plotting import LEG_COLOURS, LEG_STYLES, png_bytes, pyplot


def flow_figure(sizing: HydraulicSizing, title: str = "") -> bytes:
    """Pump flow [l/min] and hydraulic power [kW] over one gait period."""
    plt = pyplot()
    t = sizing.times
    flow = sizing.flow * L_MIN_PER_M3_S
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    top.plot(t, flow, color="tab:blue", lw=1.3, label="Q(t)")
    top.axhline(flow.mean(), color="k", ls="--", lw=0.8, label=f"mean {flow.mean():.1f} l/min")
    top.set_ylabel("pump flow [l/min]")
    top.set_ylim(0.0, 1.35 * max(float(flow.max()), 1e-9))  # room for the legend above
    top.legend(fontsize=8, loc="upper right", ncol=2)
    top.grid(alpha=0.3)
    top.set_title(title or "Oil flow of the twelve cylinders along the gait", fontsize=9)
    bottom.plot(t, sizing.power / 1e3, color="tab:red", lw=1.3)
    bottom.set_ylabel(f"p_s Q [kW] at {sizing.design.hydraulics.supply_pressure / 1e6:g} MPa")
    bottom.set_xlabel("time t [s]")
    bottom.grid(alpha=0.3)
    fig.tight_layout()
    return png_bytes(fig, "hydraulic flow and power")


def force_stroke_figure(sizing: HydraulicSizing) -> bytes:
    """Rod force [kN] against cylinder length [m] per cylinder, limits dashed."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.6))
    for j, (ax, name) in enumerate(zip(axes, NAMES, strict=True)):
        c = sizing.design.cylinders.as_tuple()[j]
        for i, leg in enumerate(LEGS):
            ax.plot(sizing.lengths[:, i, j], sizing.forces[:, i, j] / 1e3, color=LEG_COLOURS[leg],
                    ls=LEG_STYLES[leg], lw=1.1, label=leg)
        for value in (-c.max_force, c.max_force):
            ax.axhline(value / 1e3, color="k", ls="--", lw=0.8)
        for value in (c.min, c.max):
            ax.axvline(value, color="0.5", ls=":", lw=0.8)
        ax.set_xlabel(f"cy_{name} length [m]")
        ax.set_ylabel("rod force [kN] (+ push)")
        ax.set_title(f"{name}: bore/rod {1e3 * c.bore:g}/{1e3 * c.rod:g} mm, limit "
                     f"{c.max_force / 1e3:.1f} kN",
                     fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, ncol=2)
    fig.tight_layout()
    return png_bytes(fig, "cylinder force against stroke")


def before_after_figure(before: HydraulicSizing, after: HydraulicSizing) -> bytes:
    """Pump flow [l/min] and the largest |rod force| [kN] over time, before and after."""
    plt = pyplot()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for sizing, label, colour in ((before, "before", "0.5"), (after, "after", "tab:blue")):
        top.plot(sizing.times, sizing.flow * L_MIN_PER_M3_S, color=colour, lw=1.2, label=label)
        bottom.plot(sizing.times, abs(sizing.forces).max(axis=(1, 2)) / 1e3, color=colour,
                    lw=1.2, label=label)
    top.set_ylabel("pump flow [l/min]")
    bottom.set_ylabel("largest |rod force| [kN]")
    bottom.set_xlabel("time t [s]")
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    top.set_title("Before and after the optimisation", fontsize=9)
    fig.tight_layout()
    return png_bytes(fig, "optimisation before and after")
