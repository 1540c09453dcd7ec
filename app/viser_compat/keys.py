"""Arrow keys on a focused control change the control only, never the camera.

viser 1.1.1's viewer moves the camera while W A S D Q E or an arrow key is held
(``CameraControls.tsx``: a ``keydown`` listener on ``document``) unless the key lands
in a text field. A slider thumb, a button or a tab is not one, so pressing ArrowRight
on the θ1 slider also turned the view, and a projected presenter view got wrecked.

The fix runs in the page: one listener on ``document.body`` stops those keys from
bubbling on to ``document`` when the event comes from an element that has focus
(anything but the body itself, the 3D canvas or an element holding it). React
handles its events at its root element, inside the body, so the slider has seen the
key by then; viser's camera listener, one level further out, never does. With
nothing focused (a click on the 3D view) the keys still move the camera as before.

How the code gets into the page: viser inserts ``gui.add_html`` content with
innerHTML, where a ``<script>`` does not run but an image's ``onerror`` handler does.
``KEY_GUARD_HTML`` is an image that fails at once (an empty ``data:`` URL, so nothing
is fetched) and installs the listener once per page (``window.__rdlKeyGuard``). It
holds no user text. ``install`` adds it to every browser's panel.
"""

from __future__ import annotations

from app.protocols import LabAPI, SessionAPI

__all__ = ["CAMERA_KEYS", "KEY_GUARD_HTML", "install"]

CAMERA_KEYS: tuple[str, ...] = (
    "KeyW",
    "KeyA",
    "KeyS",
    "KeyD",
    "KeyQ",
    "KeyE",
    "ArrowUp",
    "ArrowDown",
    "ArrowLeft",
    "ArrowRight",
)
"""The ``KeyboardEvent.code`` values viser's viewer moves the camera on."""

_SCRIPT = (
    "if(!window.__rdlKeyGuard){window.__rdlKeyGuard=1;"
    "var k=new Set(" + repr(list(CAMERA_KEYS)).replace("'", "&quot;") + ");"
    "document.body.addEventListener('keydown',function(e){"
    "var t=e.target;if(!k.has(e.code)||t===document.body||t===document.documentElement)"
    "return;if(t.tagName==='CANVAS'||(t.querySelector&&t.querySelector('canvas')))return;"
    "e.stopPropagation();});}"
)
KEY_GUARD_HTML = (
    '<img alt="" width="0" height="0" style="display:none" data-testid="key-guard" '
    f'src="data:," onerror="{_SCRIPT}">'
)
"""The element that installs the key listener (see the module docstring)."""


def attach(session: SessionAPI) -> None:
    """Add the key guard to one browser's panel."""
    with session.lock:
        session.gui.add_html(KEY_GUARD_HTML)


def install(app: LabAPI) -> None:
    """Feature entry point (``app.viser_compat.keys:install``)."""
    app.on_session(attach)
