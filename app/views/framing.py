"""Frame the arm in the part of the 3D view that no panel covers.

viser docks the control panel (right) and the readouts (left) beside the canvas, so
the canvas is the uncovered part, and its size is what the browser reports with its
camera (``image_width`` x ``image_height``). ``ViewFramer`` collects what the scene
shows, in world coordinates:

- the arm: the base, both joints, the tip and the centroids, and the circle of the
  arm's reach around joint 1 (so the arm stays in view at every pose);
- the arm view's labels (axes, g, C1, C2, θ1, θ2), the free-body and interpretation
  arrows, arcs and labels (``FbdView.drawn_items``) and the ghost arm's
  "reference q_r(t)" label;

and puts the camera straight in front of the x-y plane (looking along −z, y up) at
the distance and offset that fit all of it, labels with their pixel size, inside the
canvas with a margin. It frames again when the canvas changes size (a window resize,
projector mode, a panel docked or resized), when the scene mode or the arm's size
changes, and when the student presses "Fit view". Moving a joint does not move the
camera. On a new canvas size it first sizes the side panels for the window
(``app.features.lecture.projector.Projector.fit_window``: narrower on a small screen).

Test hook: ``data-testid="view-frame"`` (hidden) with ``data-camera`` (JSON:
position, look_at, fov, width, height, as the browser reported them after the last
framing, or as set until the browser reports it), ``data-items`` (JSON: [x, y, z,
left, right, down, up] per item; the pixel extents of a label around its anchor
point) and ``data-count`` (framings so far).
"""

from __future__ import annotations

import html
import json
import logging
import math
import threading
from collections.abc import Callable
from typing import Any

from app.protocols import LabAPI, SessionAPI
from app.state import ArmState, Derived
from app.views.arrows import CHAR_PX, LINE_PX, PAD_PX
from app.views.scene import arm_label_places
from app.viser_compat import handle_uuid, node_props, scene_handles, tab_group_order

__all__ = [
    "FIT_VIEW_LABEL",
    "MARGIN_PX",
    "VIEW_SIZE_HTML",
    "VIEW_SIZE_LABEL",
    "Item",
    "ViewFramer",
    "attach",
    "fit_camera",
    "install",
    "label_item",
    "parse_view_size",
]

log = logging.getLogger(__name__)

FIT_VIEW_LABEL = "Fit view"
MARGIN_PX = 14.0
_FBD_LABEL_FONT = 0.8  # arrows.CHAR_PX and LINE_PX are measured at this font scale
_BASE_BELOW_M = 0.2  # the pedestal and its ground bar reach this far below joint 1

Item = tuple[float, float, float, float, float, float, float]
"""(x, y, z, left, right, down, up): a world point and the pixels around it that it covers."""


def label_item(x: float, y: float, z: float, anchor: str, text: str, font_scale: float) -> Item:
    """A label's anchor point and the pixels its text covers (viser anchor names)."""
    k = font_scale / _FBD_LABEL_FONT
    w = (len(text) * CHAR_PX + PAD_PX) * k
    h = LINE_PX * k
    vertical, _, horizontal = anchor.partition("-")
    left, right = {"left": (0.0, w), "center": (0.5 * w, 0.5 * w), "right": (w, 0.0)}[horizontal]
    down, up = {"bottom": (0.0, h), "center": (0.5 * h, 0.5 * h), "top": (h, 0.0)}[vertical]
    return (x, y, z, left, right, down, up)


def _point(x: float, y: float, z: float = 0.0) -> Item:
    return (x, y, z, 0.0, 0.0, 0.0, 0.0)


def fit_camera(
    items: list[Item], width: int, height: int, fov: float, margin: float = MARGIN_PX
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Camera position and look-at point (looking along −z) that fit every item inside a
    ``width`` x ``height`` pixel view with vertical field of view ``fov`` (rad)."""
    f = 0.5 * height / math.tan(0.5 * fov)
    room_x, room_y = max(1.0, width - 2 * margin), max(1.0, height - 2 * margin)

    def extent(s: float) -> tuple[float, float, float, float]:
        x0 = min(s * it[0] - it[3] for it in items)
        x1 = max(s * it[0] + it[4] for it in items)
        y0 = min(s * it[1] - it[5] for it in items)
        y1 = max(s * it[1] + it[6] for it in items)
        return x0, x1, y0, y1

    lo, hi = 1.0, 5000.0  # pixels per metre in the arm's plane
    for _ in range(48):
        mid = math.sqrt(lo * hi)
        x0, x1, y0, y1 = extent(mid)
        if x1 - x0 <= room_x and y1 - y0 <= room_y:
            lo = mid
        else:
            hi = mid
    s = lo
    x0, x1, y0, y1 = extent(s)
    labelled = any(it[3] or it[4] or it[5] or it[6] for it in items)
    if labelled and (x1 - x0 > room_x or y1 - y0 > room_y):
        # The labels alone are wider than the view (huge text on a tiny canvas): fit
        # the drawing's points, and let labels reach over the edges, rather than
        # shrink the arm to nothing.
        points = [(it[0], it[1], it[2], 0.0, 0.0, 0.0, 0.0) for it in items]
        return fit_camera(points, width, height, fov, margin)
    cx, cy = 0.5 * (x0 + x1) / s, 0.5 * (y0 + y1) / s
    distance = min(60.0, max(0.5, f / s))
    return (cx, cy, distance), (cx, cy, 0.0)


class ViewFramer:
    """Keeps one browser's camera framed on the arm (see the module docstring)."""

    def __init__(self, session: SessionAPI) -> None:
        self._session = session
        self._camera = session.client.camera
        self._lock = threading.RLock()
        self._size: tuple[int, int] | None = None
        # The state framed first (the framer is added without a redraw, so its
        # first update may already be a change of mode).
        self._key: tuple[Any, ...] | None = self._key_of(session.state)
        self._sent: tuple[float, float, float] | None = None
        self._items: list[Item] = []
        self.count = 0
        self.css: tuple[int, int] | None = None  # the canvas in CSS px, as the page reports it
        self.element = session.gui.add_html(self._element_html(None))
        # The page's canvas size in CSS px (the camera reports device pixels at the
        # renderer's current resolution): written by VIEW_SIZE_SCRIPT into this
        # hidden text field.
        self.size_box = add_view_size_box(session.gui, session.on_close)
        self.size_box.on_update(self._on_size)
        self._camera.on_update(self._on_camera)

    # ------------------------------------------------------------------ what is drawn

    def items(self) -> list[Item]:
        """Everything the camera must show, as items (world point + pixel extents)."""
        session = self._session
        state: ArmState = session.state
        p = state.params
        q1, q2 = state.q
        out: list[Item] = []
        reach = p.l1 + p.l2
        for k in range(16):
            a = 2.0 * math.pi * k / 16
            out.append(_point(reach * math.cos(a), reach * math.sin(a)))
        out.append(_point(0.0, -_BASE_BELOW_M))
        jx, jy = p.l1 * math.cos(q1), p.l1 * math.sin(q1)
        out.append(_point(jx, jy))
        out.append(_point(jx + p.l2 * math.cos(q1 + q2), jy + p.l2 * math.sin(q1 + q2)))
        scale = self._font_factor()
        for x, y, anchor, text in arm_label_places(p, (q1, q2)):
            out.append(label_item(x, y, 0.0, anchor, text, 1.0 * scale))
        from app.features import fbd

        feature = fbd.feature_of(session)
        if feature is not None:
            drawing = feature.drawing
            for _path, points, _label in drawing.drawn_items():
                out += [_point(*pt) for pt in points]
            # Labels where they were proposed, widened by the layout's move in pixels
            # (so that crowding at one zoom does not make the next framing zoom out).
            for (x, y, z), anchor, text, font, (dx, dy) in drawing.frame_items():
                _x, _y, _z, left, right, down, up = label_item(x, y, z, anchor, text, font)
                left, right = left + max(0.0, -dx), right + max(0.0, dx)
                down, up = down + max(0.0, -dy), up + max(0.0, dy)
                out.append((x, y, z, left, right, down, up))
        ghost = _handle(session.scene, "/sim/ghost/label")
        if ghost is not None and bool(getattr(ghost, "visible", False)):
            props = node_props(ghost)
            x, y, z = (float(c) for c in ghost.position)
            out.append(
                label_item(x, y, z, props.anchor, props.text, float(props.font_screen_scale))
            )
        return out

    def _font_factor(self) -> float:
        """How much bigger than created the arm view's labels are now (projector mode)."""
        label = _handle(self._session.scene, "/world/x_label")
        props = node_props(label)
        value = getattr(props, "font_screen_scale", None)
        return float(value) if isinstance(value, (int, float)) and value > 0 else 1.0

    # ------------------------------------------------------------------ framing

    def px_scale(self, width: int, height: int) -> float:
        """Device pixels the camera reports per CSS pixel of the canvas (2 on a
        high-density screen, below 1 while viser renders at a lower resolution);
        1 until the page has said how big the canvas is."""
        css = self.css
        if css is None:
            return 1.0
        kx, ky = width / css[0], height / css[1]
        if abs(kx - ky) > 0.03 * max(kx, ky):  # reports of two different sizes
            return 1.0
        return max(0.25, min(4.0, 0.5 * (kx + ky)))

    def frame(self) -> bool:
        """Frame the camera now; False while the browser has not reported its view."""
        with self._lock:
            camera = self._camera
            try:
                if camera.update_timestamp == 0.0:
                    return False
                width, height = int(camera.image_width), int(camera.image_height)
                fov = float(camera.fov)
            except (AttributeError, AssertionError, TypeError, ValueError):
                return False
            if width < 8 or height < 8:
                return False
            k = self.px_scale(width, height)
            from app.features import fbd

            session = self._session
            feature = fbd.feature_of(session)
            with session.batch():  # the session's lock, then one atomic message
                if feature is not None:
                    feature.drawing.px_scale = k  # its labels' layout is in CSS px
                for again in (False, True):
                    items = self.items()
                    # Labels have a size in CSS px; the camera's image is in device pixels.
                    scaled = [(*it[:3], k * it[3], k * it[4], k * it[5], k * it[6]) for it in items]
                    position, look_at = fit_camera(scaled, width, height, fov, MARGIN_PX * k)
                    camera.up_direction = (0.0, 1.0, 0.0)
                    camera.position = position
                    camera.look_at = look_at
                    # The free-body labels were laid out for the camera as it was: lay
                    # them out again for this one, then frame what that gives.
                    if again or feature is None or not feature.drawing.relayout():
                        break
                self._items = items
                self._size = (width, height)
                self._sent = position
                self.count += 1
                # The camera as set (with the canvas size and fov the browser
                # reported); the browser's own report replaces it when it comes.
                self.element.content = self._element_html(camera)
            return True

    def fit(self) -> None:
        """Size the side panels for the window (narrower on a small screen; the
        browser answers with the canvas's new size, framed then), and frame now."""
        from app.features.lecture.projector import projector_of

        css = self.css
        if css is not None:
            projector_of(self._session).fit_window(css[0])
        self.frame()

    def _on_size(self, _event: Any) -> None:
        try:
            size = parse_view_size(str(self.size_box.value))
            if size is not None and size != self.css:
                self.css = size
                self.fit()
        except Exception:  # a callback's error would vanish in viser's thread pool
            log.exception("reading the view's size failed")

    def _on_camera(self, camera: Any) -> None:
        if self._session.closed:  # the browser switched arm: this page is gone
            return
        try:
            self._camera_changed(camera)
        except Exception:  # a callback's error would vanish in viser's thread pool
            log.exception("framing the camera failed")

    def _camera_changed(self, camera: Any) -> None:
        with self._lock:
            size = (int(camera.image_width), int(camera.image_height))
            if size != self._size:
                self.fit()
                return
            sent = self._sent
            if sent is not None:
                here = tuple(float(c) for c in camera.position)
                if max(abs(a - b) for a, b in zip(here, sent, strict=True)) < 1e-3:
                    self._sent = None  # the browser shows the framing: report it
                    self._write(camera)

    def _write(self, camera: Any) -> None:
        content = self._element_html(camera)
        with self._session.batch():
            self.element.content = content

    def _element_html(self, camera: Any) -> str:
        if camera is None:
            data = "null"
        else:
            data = json.dumps(
                {
                    "position": [float(c) for c in camera.position],
                    "look_at": [float(c) for c in camera.look_at],
                    "up": [float(c) for c in camera.up_direction],
                    "fov": float(camera.fov),
                    "width": int(camera.image_width),
                    "height": int(camera.image_height),
                }
            )
        items = json.dumps([[round(v, 6) for v in it] for it in self._items])
        return (
            f'<div data-testid="view-frame" style="display:none" data-count="{self.count}"'
            f' data-camera="{html.escape(data, quote=True)}"'
            f' data-items="{html.escape(items, quote=True)}"></div>'
        )

    # ------------------------------------------------------------------ view protocol

    @staticmethod
    def _key_of(state: ArmState) -> tuple[Any, ...]:
        return (state.view.mode, state.view.option("fbd.exploded"), state.params)

    def update(self, state: ArmState, derived: Derived, previous: ArmState | None) -> None:
        """Frame again when the scene mode, the exploded view or the arm's size changed."""
        key = self._key_of(state)
        if key != self._key:
            self._key = key
            # On a thread of its own: it waits for the session's lock, so the
            # drawing views have placed this state's arrows and labels by then.
            threading.Thread(target=self.frame, daemon=True).start()


VIEW_SIZE_LABEL = "rdl-view-size"
"""The hidden text field the page writes its canvas size into ("W H", CSS px)."""

_REPORT_UUIDS: set[str] = set()
_REPORT_LOCK = threading.Lock()


def add_view_size_box(gui: Any, on_close: Callable[[Callable[[], None]], None]) -> Any:
    """The hidden "W H" field and the script that writes it, registered as a page
    report: the page writes it by itself, so it is no student's touch (a lecture's
    follower is not detached by its own window's size)."""
    box = gui.add_text(VIEW_SIZE_LABEL, initial_value="")
    gui.add_html(VIEW_SIZE_HTML)
    uuid = handle_uuid(box)
    with _REPORT_LOCK:
        _REPORT_UUIDS.add(uuid)

    def forget() -> None:
        with _REPORT_LOCK:
            _REPORT_UUIDS.discard(uuid)

    on_close(forget)
    return box


def is_page_report(widget_uuid: str) -> bool:
    """True for a field the page writes by itself (see ``add_view_size_box``)."""
    with _REPORT_LOCK:
        return widget_uuid in _REPORT_UUIDS


_MAX_VIEW_PX = 20000


def parse_view_size(text: str) -> tuple[int, int] | None:
    """(width, height) from the page's "W H" report; None for anything else (the
    field is a client's to write, so only two small whole numbers are taken)."""
    if len(text) > 16:
        return None
    parts = text.split()
    if len(parts) != 2 or not all(p.isascii() and p.isdigit() and len(p) <= 5 for p in parts):
        return None
    w, h = int(parts[0]), int(parts[1])
    if not (8 <= w <= _MAX_VIEW_PX and 8 <= h <= _MAX_VIEW_PX):
        return None
    return w, h


# viser's page sends the GUI updates of a panel through one sender that keeps only
# the newest message of each 50 ms, whatever its control: a size report sent between
# two of the student's changes swallowed the first (a checkbox click or a slider
# value was lost while the panels settled). So the script reports at most every
# 250 ms, and never within 250 ms of the student's own input. (The script is joined
# onto one line: no // comments inside it.)
_VIEW_SIZE_SCRIPT = """
(function () {
  if (window.__rdlViewSize) return;
  window.__rdlViewSize = true;
  var LABEL = '@LABEL@';
  var box = null, sent = '';
  function find() {
    if (box && document.body.contains(box)) return box;
    box = null;
    var labels = document.querySelectorAll('label');
    for (var i = 0; i < labels.length; i++) {
      if (labels[i].textContent.trim() !== LABEL) continue;
      var row = labels[i].parentElement;
      while (row && !row.querySelector('input')) row = row.parentElement;
      if (!row) return null;
      row.style.display = 'none';
      box = row.querySelector('input');
      sent = '';
      return box;
    }
    return null;
  }
  var watched = null;
  var sizes = new ResizeObserver(function () { soon(); });
  function report() {
    var canvas = document.querySelector('canvas');
    if (canvas && canvas !== watched) { watched = canvas; sizes.observe(canvas); }
    var input = find();
    if (!canvas || !input) return;
    var r = canvas.getBoundingClientRect();
    var text = Math.round(r.width) + ' ' + Math.round(r.height);
    if (text === sent || r.width < 8 || r.height < 8) return;
    sent = text;
    var setter = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, 'value').set;
    setter.call(input, text);
    input.dispatchEvent(new Event('input', {bubbles: true}));
  }
  var QUIET = 250, timer = null, lastInput = 0;
  ['input', 'change', 'pointerdown', 'keydown', 'wheel'].forEach(function (kind) {
    document.addEventListener(kind, function (event) {
      if (event.isTrusted) lastInput = Date.now();
    }, true);
  });
  function run() {
    var idle = Date.now() - lastInput;
    if (idle < QUIET) { timer = setTimeout(run, QUIET - idle); return; }
    timer = null;
    report();
  }
  function soon() {
    if (timer === null) timer = setTimeout(run, QUIET);
  }
  new MutationObserver(soon).observe(document.body, {childList: true, subtree: true});
  window.addEventListener('resize', soon);
  soon();
})();
""".replace("@LABEL@", VIEW_SIZE_LABEL)

VIEW_SIZE_HTML = (
    '<img alt="" aria-hidden="true" src="data:," style="display:none"'
    f' onerror="{html.escape(" ".join(_VIEW_SIZE_SCRIPT.split()), quote=True)}">'
)
"""The script that reports the canvas's size in CSS px (a constant; no user text)."""


def _handle(scene: Any, path: str) -> Any:
    return scene_handles(scene).get(path)


def attach(session: SessionAPI) -> ViewFramer:
    """Add the framer and the "Fit view" button (above the control tabs) to a session."""
    gui = session.gui
    with session.lock, session.batch():
        tabs = getattr(session, "_tab_groups", {}).get("controls")
        order = None if tabs is None else tab_group_order(tabs)
        button = gui.add_button(
            FIT_VIEW_LABEL,
            hint="Frame the arm, its labels and arrows in the free part of the 3D view",
            order=None if order is None else order - 0.5,
        )
        framer = ViewFramer(session)
    button.on_click(lambda _event: framer.frame())
    framer.button = button  # type: ignore[attr-defined]
    session.add_view(framer, draw=False)
    framer.fit()  # the browser's first camera report came before the hook existed
    from app.features.lecture.projector import projector_of

    # Labels grow in projector mode: frame again once they have.
    def reframe(_on: bool) -> None:
        framer.frame()

    projector_of(session).after.append(reframe)
    return framer


def install(app: LabAPI) -> None:
    """Feature entry point (``app.views.framing:install``): frame every browser's view."""
    app.on_session(attach)
