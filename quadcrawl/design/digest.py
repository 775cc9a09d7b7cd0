"""The hash of a design's values: what generated code and cached results are keyed on."""

from __future__ import annotations

import dataclasses
import hashlib
import json

from quadcrawl.design.design import (
    BRAKING_TIME,
    FPFC_REFLEX_KEYS,
    FPFC_UNHASHED_EXTENSIONS,
    Design,
    Fpfc,
    Legs,
)

#: Keys added after designs were hashed, as ``(table, field, value before the key)``: each
#: counts only off that value, so a design that does not use it keeps its hash.
_COUNTED_OFF_BEFORE: tuple[tuple[str, str, object], ...] = (
    *(("fpfc", key, next(f.default for f in dataclasses.fields(Fpfc) if f.name == key))
      for key in FPFC_REFLEX_KEYS),
    ("stability", "braking_time", BRAKING_TIME),
    ("stability", "stoppable", False),
)


def design_digest(design: Design) -> str:
    """Hash of every value of a design (its source excluded): ``sha256:<16 hex>``.

    ``fpfc.extensions`` counts only when it is not the set the step ran before the key
    existed (:data:`~quadcrawl.design.design.FPFC_UNHASHED_EXTENSIONS`, the default until
    ``edge_reflex`` joined it), so such a design keeps the hash it had before the key
    existed, and the reference's changed with its default set. The reflexes' keys
    (:data:`~quadcrawl.design.design.FPFC_REFLEX_KEYS`) count only off their defaults.
    ``[feet]`` (the simulation's contact pads) never enters the generated code and is
    left out; ``[legs]`` counts only when its legs are not four unmirrored copies of the
    drawn one (the reading before the table existed). ``stability.braking_time`` counts
    when it is not :data:`~quadcrawl.design.design.BRAKING_TIME` (the event crawl's fixed
    ramp before the key existed) and ``stability.stoppable`` when it is true (the plain
    sway was the only one), so either changes the hash, and with it the cached sway and
    generated code.
    """
    values = dataclasses.asdict(design)
    values.pop("source", None)
    values.pop("feet", None)
    if design.fpfc.extensions == FPFC_UNHASHED_EXTENSIONS:
        values["fpfc"].pop("extensions")
    if design.legs == Legs(mirror_left=False, hind="same"):
        values.pop("legs")
    for table, key, before in _COUNTED_OFF_BEFORE:
        if getattr(getattr(design, table), key) == before:
            values[table].pop(key)
    text = json.dumps(values, sort_keys=True, default=repr)
    return "sha256:" + hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]
