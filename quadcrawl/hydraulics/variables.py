"""What :func:`~quadcrawl.hydraulics.optimise_design` may vary and minimise (no heavy imports).

Kept apart from the optimiser so that the command line can list them without loading
CasADi.
"""

from __future__ import annotations

#: The cylinders, in the design's order.
NAMES: tuple[str, ...] = ("up", "dn", "sw")

#: The objectives of :func:`optimise_design`.
OBJECTIVES: tuple[str, ...] = ("peak_force", "peak_flow", "energy")
#: Mount geometry keys (TOML names; angles in degrees in TOML, radians inside).
MOUNT_KEYS: tuple[str, ...] = (
    "leg.D_h", "leg.D_up", "leg.D_dn", "leg.D_up_s", "leg.D_dn_s",
    "leg.lambda_l_deg", "leg.lambda_s_deg", "leg.lambda_up_deg", "leg.lambda_dn_deg",
    "leg.lambda_up_s_deg", "leg.lambda_dn_s_deg")
#: Stroke keys.
STROKE_KEYS: tuple[str, ...] = tuple(f"cylinders.{n}.{end}" for n in NAMES
                                     for end in ("min", "max"))
#: Bore keys (varied by default only for ``peak_flow``).
BORE_KEYS: tuple[str, ...] = tuple(f"cylinders.{n}.bore" for n in NAMES)
#: Keys each objective does not depend on, so that varying them would let them drift
#: anywhere the constraints allow: the quasi-static rod forces ``f = J^-T F`` do not
#: depend on the bores.
UNRELATED_KEYS: dict[str, tuple[str, ...]] = {"peak_force": BORE_KEYS}
#: Names ``--vary`` accepts for groups of keys.
GROUPS: dict[str, tuple[str, ...]] = {"mounts": MOUNT_KEYS, "strokes": STROKE_KEYS,
                                      "bores": BORE_KEYS}

#: How ``optimize`` relates the pairs: ``shared`` (one geometry for all four legs, a
#: mirrored leg seeing it through its mirror) or ``separate`` (the front pair and the hind
#: pair each their own; left and right of a pair stay mirror images).
PAIRS: tuple[str, ...] = ("shared", "separate")
#: The legs of each pair, right leg (the drawn frame's) last.
PAIR_LEGS: dict[str, tuple[str, ...]] = {"front": ("LF", "RF"), "hind": ("LB", "RB")}
