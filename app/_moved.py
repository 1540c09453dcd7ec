"""Old import paths of features that moved into app/features/, kept working.

The lessons and lecture packages were ``app.lessons`` and ``app.lecture`` before they
moved to ``app/features/lessons/`` and ``app/features/lecture/``. Code outside this
repository may still import the old names (``app.lessons.check_answer`` is a public
API). An import of ``app.lessons`` or ``app.lessons.<module>`` gives the very module
object of the new path, so there is one copy of each module and of its state, and
``app.lessons.exercises is app.features.lessons.exercises``.

The app's own code imports the new paths only (tests/test_moved.py checks both).
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
from types import ModuleType

__all__ = ["MOVED", "install"]

MOVED: dict[str, str] = {
    "app.lessons": "app.features.lessons",
    "app.lecture": "app.features.lecture",
}
"""Old package name -> where it lives now."""


def _target(name: str) -> str | None:
    for old, new in MOVED.items():
        if name == old or name.startswith(old + "."):
            return new + name[len(old) :]
    return None


class _Alias(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds an old name and loads it as the module of its new name."""

    def find_spec(
        self, fullname: str, path: object = None, target: object = None
    ) -> importlib.machinery.ModuleSpec | None:
        new = _target(fullname)
        if new is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, self, is_package=True)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        new = _target(spec.name)
        assert new is not None
        return importlib.import_module(new)

    def exec_module(self, module: ModuleType) -> None:
        """Nothing: the module ran under its new name."""


_FINDER = _Alias()


def install() -> None:
    """Put the alias finder on ``sys.meta_path`` (once)."""
    if _FINDER not in sys.meta_path:
        sys.meta_path.insert(0, _FINDER)  # before the path finder: one module, not two
