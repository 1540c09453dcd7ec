"""The typed API a feature sees: ``Page`` (any browser's page), ``SessionAPI`` (one
browser in the 2-link house) and ``LabAPI`` (the server).

Features (app/features/: lessons, lecture, fbd, simulate, robot; app/views' feature
views; app/cluster) type their parameters with these protocols instead of ``Any`` or
a concrete class, so no feature imports the house it plugs into (no import cycles:
app.session imports the controls, which would otherwise import app.session back) and
mypy checks every use.
``app.session.Session`` satisfies ``SessionAPI``; ``app.server.LabApp`` satisfies
``LabAPI``; ``app.features.robot.room.RobotRoom`` satisfies ``Page``.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from contextlib import AbstractContextManager
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    import viser

    from app.config import AppConfig
    from app.state import ArmState, Derived
    from app.views import View

__all__ = ["LabAPI", "Page", "SessionAPI"]


class Page(Protocol):
    """What every browser's page offers, whatever arm it shows (projector mode,
    framing): its client, GUI and scene, its lock, and one-message batches."""

    client: viser.ClientHandle
    lock: threading.RLock
    closed: bool

    # viser 1.1.1's handle types mark settable values read-only (a dropdown's value,
    # a uplot's series), so the GUI and scene are typed loosely here
    @property
    def gui(self) -> Any: ...

    @property
    def scene(self) -> Any: ...

    def batch(self) -> AbstractContextManager[None]: ...

    def redraw(self) -> None: ...

    def on_close(self, callback: Callable[[], object]) -> None: ...


class SessionAPI(Page, Protocol):
    """One browser in the 2-link house (``app.session.Session``): its state, its views
    and tabs. Every change goes through ``set_state``/``apply``/``update``/``reset``
    and redraws every view in one message."""

    config: AppConfig
    app: Any
    features: dict[str, Any]
    """What features keep per browser, by name (one registry, not attributes set
    from outside)."""

    @property
    def state(self) -> ArmState: ...

    @property
    def derived(self) -> Derived: ...

    def set_state(self, state: ArmState, *, full: bool = False) -> bool: ...

    def apply(self, change: Callable[[ArmState], ArmState]) -> bool: ...

    def update(self, **changes: Any) -> bool: ...

    def reset(self) -> None: ...

    def one_window(self) -> AbstractContextManager[None]: ...

    def wait_sent(self, timeout_s: float, poll_s: float = 0.0002) -> bool: ...

    def add_view(self, view: View, *, draw: bool = True) -> View: ...

    def add_tab(self, label: str, icon: Any = None, *, where: Any = "controls") -> Any: ...

    def close(self) -> None: ...


class LabAPI(Protocol):
    """The server a feature's ``install`` gets (``app.server.LabApp``), and the shared
    services features put on it: the lesson catalogue and its loading thread, the
    Redis bus of a cluster and the state sync that uses it (None until installed)."""

    config: AppConfig
    server: Any  # the viser server (its public API only)
    lessons: Any
    lessons_loader: Any
    bus: Any
    state_sync: Any
    lecture: Any  # the lecture of --lecture (app.lecture), and what prepared it
    lecture_prepared: Any
    exercise_hold: Any  # hooks the lecture gives the lessons tab (see LabApp)
    lesson_arm: Any
    lesson_tab_ready: Any

    @property
    def port(self) -> int: ...

    def on_session(self, hook: Callable[[SessionAPI], object]) -> Any: ...

    def switch_arm(self, client: viser.ClientHandle, key: str, lesson: Any = None) -> bool: ...

    def on_room(self, hook: Callable[[Any, Any], object]) -> Any: ...

    def take_lesson_place(self, client_id: int) -> Any: ...


if TYPE_CHECKING:  # the house's classes keep the contracts (mypy checks these lines)
    from app.features.robot.room import RobotRoom
    from app.server import LabApp
    from app.session import Session

    _session: type[SessionAPI] = Session
    _room: type[Page] = RobotRoom
    _lab: type[LabAPI] = LabApp
