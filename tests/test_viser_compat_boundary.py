"""Every reach below viser's public API lives in app.viser_compat.

The rest of the app uses viser's public names only; what it needs of viser's
internals it asks of app.viser_compat, whose version check covers them. This test
reads the source of every other module and fails on a private viser attribute.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from app import viser_compat

APP = Path(__file__).resolve().parents[1] / "app"

# viser's private attributes (and the websockets internals viser keeps) that the
# compat package wraps; "._impl" is the private state behind every viser handle.
PRIVATE = re.compile(
    r"\._impl\b|[\"']_impl[\"']|_handle_from_node_name|_gui_input_handle_from_uuid"
    r"|_websock_server|_live_connections|_incoming_handlers|_websock_connection"
    r"|from viser import _messages|from viser\._messages|viser\.infra"
)


def _modules() -> list[Path]:
    return sorted(p for p in APP.rglob("*.py") if "viser_compat" not in p.parts)


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(APP)))
def test_no_module_outside_the_compat_package_reaches_viser_internals(path: Path) -> None:
    hits = [
        f"{path.name}:{n}: {line.strip()}"
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        if PRIVATE.search(line) and not line.lstrip().startswith("#")
    ]
    assert not hits, "\n".join(hits)


def test_the_compat_readers_fall_back_to_unknown_on_other_objects() -> None:
    class Plain:
        pass

    thing = Plain()
    assert viser_compat.scene_handles(thing) == {}
    assert viser_compat.node_props(thing) is None
    assert viser_compat.node_removed(thing) is False
    assert viser_compat.tab_group_order(thing) is None
