"""The controls of one browser: joint sliders, parameter boxes, term toggles and Reset.

Controls write the state; they are also a view, because the state can change from
elsewhere (Reset, a lesson preset, a presenter) and the widgets must then follow.

Rules kept here:
- Every value from the browser is validated on the server (NaN, inf, out of range,
  m <= 0, lc > l, ...). An invalid value shows a message under its field naming the
  field; the state keeps its last valid value and nothing else changes. The message
  goes away once the field holds a valid value again.
- A listener never sets what it listens to: viser calls a widget's callbacks for the
  server's own writes too, at once and with no client; the callbacks ignore those
  (``from_student``).
- Callbacks run on viser's thread pool, some time after viser stored the value in
  the widget; a playback frame may write the slider in that gap. So a slider's
  value is read on viser's event loop the moment it is applied (``SentValues``) and
  the callback applies that value under the session lock.
"""

from __future__ import annotations

import html
from typing import TYPE_CHECKING, Any

from app.state import (
    JOINT_INPUTS,
    PARAM_INPUTS,
    TERM_COLOURS,
    TERM_TITLES,
    TERMS,
    ArmState,
    Derived,
    format_param,
    joint_input,
    parse_param_text,
    validate_joint,
    validate_param,
)
from app.units import on_screen
from app.viser_compat.wire import set_value

if TYPE_CHECKING:
    from app.protocols import SessionAPI

__all__ = ["ControlsView", "error_html", "readable_error"]

_ERROR_STYLE = (
    "color:#b3261e;background:#fdecea;border-left:3px solid #b3261e;font-size:12.5px;"
    "line-height:1.3;padding:3px 6px;margin:0 0 6px 0;border-radius:2px"
)

_TERM_HINTS = {
    "inertial": "H_ii q̈_i: the joint's own acceleration",
    "coupling": "H_ij q̈_j: the other joint's acceleration",
    "centripetal": "h_ijj q̇_j²: squares of joint rates",
    "coriolis": "h_ijk q̇_j q̇_k (j ≠ k): products of joint rates",
    "gravity": "G_i: the moments of the weights",
}


def readable_error(message: str) -> str:
    """Tidy a validation message for the screen (≤, and units as app.units shows them)."""
    return on_screen(message.replace("<=", "≤").replace(">=", "≥"))


def error_html(message: str) -> str:
    """The message box under a field; ``message`` is escaped."""
    text = html.escape(readable_error(message))
    return f'<div role="alert" style="{_ERROR_STYLE}">⚠ {text}</div>'


def _close(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-9 * (1.0 + abs(b))


def _shows(text: Any, name: str, value: float) -> bool:
    """True when a box's text already reads as ``value`` (kept as the user typed it)."""
    if not isinstance(text, str):
        return False  # a raw client's number: write the canonical text back
    try:
        return parse_param_text(name, text) == value
    except ValueError:
        return False


def from_student(event: Any) -> bool:
    """Whether a control's callback runs for a browser's change: viser also calls it
    for the server's own writes, with no client."""
    return getattr(event, "client_id", None) is not None


class SentValues:
    """The value a student sent to each slider, taken on viser's event loop right
    after viser applied it and before any other thread can write the slider again.

    ``watch`` must come before the slider's ordinary callback: viser awaits a
    coroutine callback inline and submits plain ones to its pool afterwards."""

    def __init__(self) -> None:
        self._values: dict[str, Any] = {}

    def watch(self, key: str, handle: Any) -> None:
        async def snapshot(event: Any) -> None:
            if from_student(event):
                self._values[key] = handle.value

        handle.on_update(snapshot)

    def take(self, key: str, handle: Any) -> Any:
        """The value sent last (once), or what the slider holds if none is kept."""
        return self._values.pop(key, handle.value)


class ControlsView:
    """Builds the widgets into the current GUI container and keeps them in sync."""

    def __init__(self, session: SessionAPI) -> None:
        self._session = session
        self._gui = session.gui
        self.sliders: dict[str, Any] = {}
        self.numbers: dict[str, Any] = {}
        self.toggles: dict[str, Any] = {}
        self.errors: dict[str, Any] = {}
        self._pending: set[str] = set()
        # The joint value (SI) each slider was last given by ``update`` or accepted
        # from the student. A redraw writes a slider only when the state holds another
        # value: viser stores a student's move in the slider before its callback
        # runs, and a full redraw in that gap (the end of the page's build, projector
        # mode) must not put the old value back over it.
        self._given: dict[str, float] = {}
        self._sent = SentValues()
        self.reset_button: Any = None

    # ------------------------------------------------------------------ building

    def _error_slot(self, key: str) -> None:
        self.errors[key] = self._gui.add_html("", visible=False)

    def build_joint_controls(self, state: ArmState) -> None:
        """The six joint sliders (degrees for θ, SI for rates) and the Reset button."""
        gui = self._gui
        for spec in JOINT_INPUTS:
            handle = gui.add_slider(
                spec.label,
                min=spec.minimum,
                max=spec.maximum,
                step=spec.step,
                initial_value=round(spec.display(state.joint(spec.key)), 9),
            )
            self._sent.watch(spec.key, handle)
            handle.on_update(self._slider_callback(spec.key))
            self.sliders[spec.key] = handle
            self._given[spec.key] = state.joint(spec.key)
            self._error_slot(spec.key)
        self.reset_button = gui.add_button("Reset everything", hint="All inputs back to defaults")
        self.reset_button.on_click(lambda _event: self._session.reset())

    def build_param_controls(self, state: ArmState) -> None:
        """Number boxes for m1, m2, l1, l2, lc1, lc2, I1, I2 and g (SI, unit in the label).

        They are text fields read on the server (``parse_param_text``): a browser's
        number field drops the characters it does not expect before anything is
        sent, so "1e9" arrived as 19 and "abc" as nothing at all.
        """
        gui = self._gui
        values = state.params.as_dict()
        for spec in PARAM_INPUTS:
            handle = gui.add_text(
                spec.label, format_param(values[spec.name]), hint=spec.description
            )
            handle.on_update(self._number_callback(spec.name))
            self.numbers[spec.name] = handle
            self._error_slot(spec.name)

    def build_term_toggles(self, state: ArmState) -> None:
        """One checkbox per term; a hidden term disappears from every view."""
        gui = self._gui
        swatches = "".join(
            f'<span style="display:inline-flex;align-items:center;margin:0 10px 2px 0">'
            f'<span style="width:11px;height:11px;border-radius:2px;background:{TERM_COLOURS[t]};'
            f'margin-right:4px"></span>{TERM_TITLES[t]}</span>'
            for t in TERMS
        )
        gui.add_html(
            '<div style="font-size:12.5px;padding:2px 8px 6px 8px;color:#333">'
            f"<div style='margin-bottom:4px'>Terms shown in every view:</div>{swatches}</div>"
        )
        for term in TERMS:
            handle = gui.add_checkbox(
                TERM_TITLES[term], state.view.shows(term), hint=_TERM_HINTS[term]
            )
            handle.on_update(self._toggle_callback(term))
            self.toggles[term] = handle

    # ------------------------------------------------------------------ callbacks

    def _show_error(self, key: str, message: str) -> None:
        slot = self.errors[key]
        slot.content = error_html(message)
        slot.visible = True

    def _clear_error(self, key: str) -> None:
        slot = self.errors[key]
        if slot.visible:
            slot.visible = False
            slot.content = ""

    def _slider_callback(self, key: str) -> Any:
        def callback(event: Any) -> None:
            session = self._session
            if not from_student(event):
                return  # the echo of this view's own write (``update``)
            with session.lock:
                raw = self._sent.take(key, self.sliders[key])
                if session.closed:
                    return
                try:
                    value_si = validate_joint(key, raw)
                except ValueError as exc:
                    self._given.pop(key, None)  # it holds a refused value: redraw it
                    with session.batch():
                        self._show_error(key, str(exc))
                    return
                with session.batch():
                    self._clear_error(key)
                    session.apply(lambda s: s.with_joint(key, value_si))
                self._given[key] = session.state.joint(key)

        return callback

    def _number_callback(self, name: str) -> Any:
        def callback(event: Any) -> None:
            session = self._session
            if not from_student(event):
                return
            with session.lock:
                if session.closed:
                    return
                raw = self.numbers[name].value
                current = session.state.params
                try:
                    params = validate_param(current, name, parse_param_text(name, raw))
                except ValueError as exc:
                    message = str(exc)
                    if not message.startswith(name):
                        message = f"{name} = {str(raw)[:40]!r} was not accepted: {message}"
                    with session.batch():
                        self._show_error(name, message)
                    self._pending.add(name)
                    return
                with session.batch():
                    self._clear_error(name)
                    self._pending.discard(name)
                    # A field left invalid earlier may have become valid (e.g. lc1
                    # after l1 grew): apply it now so box and state agree.
                    for other in sorted(self._pending):
                        try:
                            typed = parse_param_text(other, self.numbers[other].value)
                            params = validate_param(params, other, typed)
                        except ValueError:
                            continue
                        self._clear_error(other)
                        self._pending.discard(other)
                    session.apply(lambda s: s.replace(params=params))

        return callback

    def _toggle_callback(self, term: str) -> Any:
        def callback(event: Any) -> None:
            session = self._session
            if not from_student(event):
                return
            with session.lock:
                if session.closed:
                    return
                visible = bool(self.toggles[term].value)
                session.apply(lambda s: s.replace(view=s.view.with_term(term, visible)))

        return callback

    # ------------------------------------------------------------------ view

    def reset(self) -> None:
        """Forget invalid entries; the following full redraw rewrites every widget."""
        self._pending.clear()
        self._given.clear()
        for key in list(self.errors):
            self._clear_error(key)

    def update(self, state: ArmState, derived: Derived, previous: ArmState | None) -> None:
        """Make the widgets show ``state`` where it changed (all if ``previous`` is None)."""
        for key, handle in self.sliders.items():
            value = state.joint(key)
            if previous is not None and previous.joint(key) == value:
                continue
            if self._given.get(key) == value:
                if previous is None:
                    self._clear_error(key)
                continue  # given already: the slider holds it or a newer move
            self._given[key] = value
            shown = joint_input(key).display(value)
            if not _close(float(handle.value), shown):
                set_value(handle, round(shown, 9))  # no callbacks: they ignore it anyway
            self._clear_error(key)
        if previous is not None and previous.params == state.params:
            if previous.view.visible_terms == state.view.visible_terms:
                return  # a joint moved: the boxes and toggles stay as they are
        params = state.params.as_dict()
        before = previous.params.as_dict() if previous is not None else None
        for name, handle in self.numbers.items():
            if before is not None and before[name] == params[name]:
                continue
            if not _shows(handle.value, name, params[name]):
                handle.value = format_param(params[name])
            self._clear_error(name)
            self._pending.discard(name)
        for term, handle in self.toggles.items():
            shown_term = state.view.shows(term)
            if bool(handle.value) != shown_term:
                set_value(handle, shown_term)
