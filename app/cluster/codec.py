"""ArmState to and from JSON, for keeping a browser's state in Redis.

What comes back from Redis is checked like any other input: the same validators
as the sliders and boxes, a size cap, and only plain JSON values in the view
options. A stored state that fails any check is dropped (``decode_state`` returns
None), never half applied.
"""

from __future__ import annotations

import json
import math
from typing import Any

from app.physics import ArmParams
from app.state import JOINT_INPUTS, TERMS, ArmState, ViewOptions, validate_joint

__all__ = ["MAX_STATE_BYTES", "decode_state", "encode_state"]

MAX_STATE_BYTES = 16_384
_PLAIN = (str, int, float, bool, type(None))


def encode_state(state: ArmState) -> bytes:
    """The state as compact JSON (SI units; view options whose values are plain)."""
    extra = [[k, v] for k, v in state.view.extra if isinstance(v, _PLAIN)]
    doc = {
        "q": list(state.q),
        "qd": list(state.qd),
        "qdd": list(state.qdd),
        "params": state.params.as_dict(),
        "terms": sorted(state.view.visible_terms),
        "mode": state.view.mode,
        "extra": extra,
    }
    return json.dumps(doc, separators=(",", ":"), allow_nan=False).encode()


def _joint_values(doc: dict[str, Any], group: str) -> tuple[float, float]:
    values = doc.get(group)
    if not isinstance(values, list) or len(values) != 2:
        raise ValueError(f"{group} must be a list of two numbers")
    out = []
    for spec in (j for j in JOINT_INPUTS if j.group == group):
        raw = values[spec.index]
        if isinstance(raw, bool) or not isinstance(raw, (int, float)) or not math.isfinite(raw):
            raise ValueError(f"{spec.key} must be a finite number")
        validate_joint(spec.key, spec.display(float(raw)))  # the slider's range
        out.append(float(raw))  # kept exactly (the degree round trip is not)
    return (out[0], out[1])


def decode_state(data: bytes | None) -> ArmState | None:
    """The ArmState in ``data``, or None when there is none or it fails a check."""
    if not data or len(data) > MAX_STATE_BYTES:
        return None
    try:
        doc = json.loads(data)
        if not isinstance(doc, dict):
            return None
        q, qd, qdd = (_joint_values(doc, g) for g in ("q", "qd", "qdd"))
        params_doc = doc.get("params")
        if not isinstance(params_doc, dict):
            return None
        params = ArmParams(**{k: float(v) for k, v in params_doc.items()})
        terms = doc.get("terms")
        mode = doc.get("mode")
        extra = doc.get("extra", [])
        if not isinstance(terms, list) or not set(terms) <= set(TERMS):
            return None
        if not isinstance(mode, str) or len(mode) > 40 or not isinstance(extra, list):
            return None
        pairs = []
        for item in extra[:64]:
            if (
                isinstance(item, list)
                and len(item) == 2
                and isinstance(item[0], str)
                and isinstance(item[1], _PLAIN)
            ):
                pairs.append((item[0], item[1]))
        view = ViewOptions(frozenset(terms), mode, tuple(sorted(pairs)))
        return ArmState(q=q, qd=qd, qdd=qdd, params=params, view=view)
    except (ValueError, TypeError, KeyError, RecursionError):
        return None
