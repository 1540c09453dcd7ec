"""Views of one browser's state. Every view has the same small interface (``View``).

A view reads (state, derived) and updates its own viser handles; it never changes
the state. ``update`` is called inside the session's atomic block, so everything a
change causes reaches the browser together. ``previous`` is the state drawn last
time, or None for a full redraw (first draw, reset): a view may compare it with
``state`` to skip work.

This package imports nothing heavy; import the modules (``app.views.scene``,
``app.views.panels``, ``app.views.controls``) where they are used.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

if TYPE_CHECKING:
    from app.state import ArmState, Derived

__all__ = ["View"]


@runtime_checkable
class View(Protocol):
    """Anything the session redraws on every change.

    Optional extras a view may define: ``reset()`` (called by Session.reset before
    the defaults are drawn) and ``close()`` (called when the browser goes away).
    """

    def update(self, state: ArmState, derived: Derived, previous: ArmState | None) -> None:
        """Bring the view's handles in line with ``state`` and ``derived``."""
        ...
