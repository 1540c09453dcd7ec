"""One browser's session: its own GUI, scene, state and views.

A Session is created for every client in ``server.on_client_connect`` and uses only
``client.gui`` and ``client.scene`` (never the shared ``server.gui``), so no browser
can see or change another's state.

Data flow (docs/architecture.md):

    widget callback -> Session.apply(change) -> ArmState -> recompute() -> Derived
                    -> every registered View.update(...) inside one client.atomic()
                    -> client.flush()

Extension points for features (free-body arrows, lessons, simulation, lecture mode):

- ``session.add_view(view)``: redraw ``view`` on every change (see app.views.View).
- ``session.add_tab(label, icon, where="controls" | "readouts")``: a new tab in the
  controls tab group (right) or the readouts panel (left); use it as a context
  manager and add widgets with ``session.gui``.
- ``session.state`` / ``session.derived``: read the current values.
- ``session.apply(fn)`` / ``session.set_state(state)`` / ``session.reset()``: change it.
- ``session.batch()``: group widget updates made outside a redraw into one message.
- ``session.one_window()`` / ``session.wait_sent(timeout)``: send a redraw as one
  pre-encoded window and wait for it (the lecture mirror; app/viser_compat/window.py).
- ``session.on_close(fn)``: run ``fn()`` when the browser goes away.
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any, Literal

from app.config import AppConfig
from app.state import ArmState, Derived, recompute
from app.views import View

if TYPE_CHECKING:
    import viser

__all__ = ["READOUT_WIDTH", "BuildCancelled", "Session", "TabPlace"]

log = logging.getLogger(__name__)

TabPlace = Literal["controls", "readouts"]
READOUT_WIDTH = 440  # px, the left panel with the torque ledger and matrices


class BuildCancelled(Exception):
    """The browser left while its session was being built (``alive()`` turned False)."""


class Session:
    """State and views of one connected browser. Thread-safe: all changes take ``lock``.

    ``alive``, if given, is asked between the steps of building the UI; once it
    returns False the build stops with ``BuildCancelled`` (the browser has left,
    so nobody would see the rest).
    """

    def __init__(
        self,
        client: viser.ClientHandle,
        *,
        config: AppConfig | None = None,
        app: Any = None,
        state: ArmState | None = None,
        build_ui: bool = True,
        alive: Callable[[], bool] | None = None,
    ) -> None:
        self.client = client
        self._alive = alive
        self.gui = client.gui
        self.scene = client.scene
        self.config = config if config is not None else AppConfig()
        self.app = app
        self.lock = threading.RLock()
        self.closed = False
        self._state = state if state is not None else ArmState.default()
        self._derived = recompute(self._state)
        self._drawn: ArmState | None = None
        self._views: list[View] = []
        self._close_callbacks: list[Callable[[], object]] = []
        self._capture: list[Any] | None = None  # messages of a one_window() block
        self._sent: threading.Event | None = None  # the last one_window() send
        self._tab_groups: dict[str, Any] = {}
        # The default page's parts, set by its build (app.views.house.build_house).
        self.controls: Any = None
        self.readouts: Any = None
        self.scene_view: Any = None
        self.torque_panel: Any = None
        self.matrix_panel: Any = None
        self.state_view: Any = None
        self.features: dict[str, Any] = {}  # what features keep per browser, by name
        if build_ui:
            from app.views.house import build_house  # trimesh: off the start-up path

            build_house(self)

    # ------------------------------------------------------------------ reading

    @property
    def state(self) -> ArmState:
        """The current inputs (immutable)."""
        return self._state

    @property
    def derived(self) -> Derived:
        """The values computed from ``state`` by the last recompute."""
        return self._derived

    @property
    def views(self) -> tuple[View, ...]:
        """The registered views, in drawing order."""
        return tuple(self._views)

    # ------------------------------------------------------------------ changing

    def set_state(self, state: ArmState, *, full: bool = False) -> bool:
        """Make ``state`` current: one recompute, then one atomic redraw of every view.

        Returns False (and draws nothing) when ``state`` equals the current state,
        unless ``full`` asks for a complete redraw.
        """
        if not isinstance(state, ArmState):
            raise TypeError(f"state must be an ArmState (got {type(state).__name__})")
        with self.lock:
            if self.closed:
                return False
            if state == self._state and not full:
                return False
            derived = recompute(state)
            self._state, self._derived = state, derived
            self._draw(previous=None if full else self._drawn)
            return True

    def apply(self, change: Callable[[ArmState], ArmState]) -> bool:
        """Replace the state by ``change(state)`` atomically (read-modify-write under the lock)."""
        with self.lock:
            return self.set_state(change(self._state))

    def update(self, **changes: Any) -> bool:
        """Shorthand: ``update(q=(0.1, 0.2))`` is ``apply(lambda s: s.replace(q=...))``."""
        return self.apply(lambda s: s.replace(**changes))

    def reset(self) -> None:
        """Every input back to its default, every view redrawn."""
        with self.lock, self.batch():
            for view in self._views:
                hook = getattr(view, "reset", None)
                if callable(hook):
                    self._guard(view, hook)
            # Reset sets the arm back, not the lesson step the page shows
            self.set_state(ArmState.default().replace(lesson=self._state.lesson), full=True)

    def redraw(self) -> None:
        """Draw every view from scratch with the current state."""
        with self.lock:
            self._draw(previous=None)

    @contextlib.contextmanager
    def batch(self) -> Iterator[None]:
        """Group GUI/scene updates into one atomic message, flushed at the end."""
        with self.lock:
            with self._atomic():
                yield
            self._flush()

    @contextlib.contextmanager
    def one_window(self) -> Iterator[None]:
        """Send everything drawn inside the block as one pre-encoded window.

        For the lecture's mirror, which redraws many followers in turn: it skips
        viser's per-message buffering (app.viser_compat.window explains how order is kept).
        ``wait_sent`` then waits for that window. Do not wait inside the block for a
        reply from the browser: nothing is sent before the block ends.
        """
        from app.viser_compat import window

        with self.lock:
            if self._capture is not None:  # nested: the outer block sends
                yield
                return
            messages: list[Any] | None = None
            try:
                with window.captured(self.client) as messages:
                    self._capture = messages
                    yield
            finally:
                self._capture = None
                # Even after an error: the handles already hold what was drawn.
                if messages is not None:
                    self._sent = window.send_window(self.client, messages)

    def wait_sent(self, timeout_s: float, poll_s: float = 0.0002) -> bool:
        """Wait (at most ``timeout_s``) until what was queued for this browser has gone
        out; returns False on time-out."""
        deadline = time.perf_counter() + timeout_s
        sent = self._sent
        if sent is not None and not sent.wait(timeout_s):
            return False
        while self.has_unsent():
            if time.perf_counter() >= deadline:
                return False
            time.sleep(poll_s)
        return True

    def _atomic(self) -> contextlib.AbstractContextManager[Any]:
        # Inside one_window() everything is one window already.
        return contextlib.nullcontext() if self._capture is not None else self.client.atomic()

    def _flush(self) -> None:
        if self._capture is None:
            self.client.flush()

    def _guard(self, view: object, fn: Callable[[], Any]) -> None:
        try:
            fn()
        except Exception:  # a broken feature view must not take the others down
            log.exception("view %r failed", view)

    def _draw(self, previous: ArmState | None) -> None:
        state, derived = self._state, self._derived
        with self._atomic():
            for view in self._views:
                self._guard(view, lambda v=view: v.update(state, derived, previous))  # type: ignore[misc]
        self._drawn = state
        self._flush()

    # ------------------------------------------------------------------ extending

    def add_view(self, view: View, *, draw: bool = True) -> View:
        """Register ``view``; it is drawn now (unless ``draw`` is False) and on every change."""
        if not callable(getattr(view, "update", None)):
            raise TypeError(f"{view!r} has no update(state, derived, previous) method")
        with self.lock:
            self._views.append(view)
            if draw and not self.closed:
                with self._atomic():
                    self._guard(view, lambda: view.update(self._state, self._derived, None))
                self._flush()
        return view

    def remove_view(self, view: View) -> None:
        """Stop redrawing ``view`` (its handles are left as they are)."""
        with self.lock:
            if view in self._views:
                self._views.remove(view)

    def add_tab(self, label: str, icon: Any = None, *, where: TabPlace = "controls") -> Any:
        """A new tab (a viser GuiTabHandle; use ``with`` to fill it) in the given place."""
        group = self._tab_groups.get(where)
        if group is None:
            raise ValueError(f"where must be one of {sorted(self._tab_groups)} (got {where!r})")
        return group.add_tab(label, icon)

    def has_unsent(self) -> bool:
        """True while messages queued for this browser have not been sent yet."""
        from app.viser_compat import window

        return window.has_unsent(self.client)

    def on_close(self, callback: Callable[[], object]) -> None:
        """Run ``callback()`` once when the browser disconnects."""
        self._close_callbacks.append(callback)

    def close(self) -> None:
        """Called on disconnect: stop redrawing, run close hooks."""
        with self.lock:
            if self.closed:
                return
            self.closed = True
            hooks = [getattr(v, "close", None) for v in self._views]
        for hook in hooks:
            if callable(hook):
                self._guard(hook, hook)
        for callback in self._close_callbacks:
            self._guard(callback, callback)

    # ------------------------------------------------------------------ the default UI

    def check_alive(self) -> None:
        """Raise ``BuildCancelled`` once the browser being built for has left."""
        if self._alive is not None and not self._alive():
            self.closed = True
            raise BuildCancelled

    def set_tab_group(self, where: TabPlace, group: Any) -> None:
        """Where ``add_tab(..., where=where)`` puts its tabs (set by the house's build)."""
        self._tab_groups[where] = group
