"""Optional features installed on the app at start-up (free-body view, lessons, ...).

Each entry is ``"module:function"``. The function receives the running ``LabApp``
and typically registers a per-browser hook with ``app.on_session(hook)``; the hook
gets each new ``Session`` after the default UI is built and may add tabs
(``session.add_tab``) and views (``session.add_view``). Features are imported after
the server already answers, so they may import heavy modules.

A feature that fails to import or install is reported and skipped; the app runs on.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

__all__ = ["DEFAULT_FEATURES", "load_feature"]

DEFAULT_FEATURES: tuple[str, ...] = (
    "app.features.fbd:install",
    "app.features.lessons.tab:install",
    "app.features.simulate:install",
    "app.views.grab:install",  # drag the tip (inverse kinematics) or turn one joint
    "app.viser_compat.keys:install",  # arrow keys on a control leave the camera alone
    "app.features.lecture.projector:install",  # "Large text (projector mode)" for every browser
    "app.views.framing:install",  # the camera frames the arm; "Fit view"
    "app.features.lecture:install",  # does nothing unless --lecture
    "app.cluster.sync:install",  # does nothing unless --redis
    "app.features.robot:install",  # the "Arm" chooser: any serial arm (not in lecture mode)
)
"""Features every server installs unless AppConfig.features says otherwise."""


def load_feature(spec: str) -> Callable[[Any], None]:
    """Import ``"package.module:function"`` and return the function."""
    module_name, sep, attr = spec.partition(":")
    if not sep or not module_name or not attr:
        raise ValueError(f"feature {spec!r} must look like 'package.module:function'")
    module = importlib.import_module(module_name)
    fn = getattr(module, attr, None)
    if not callable(fn):
        raise ValueError(f"feature {spec!r}: {module_name} has no callable {attr!r}")
    return fn
