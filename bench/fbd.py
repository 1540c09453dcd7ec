"""Benchmark one redraw of the free-body view against the arm view, in the same run.

    python bench/fbd.py

A slider drag changes the state on every message; each change redraws every view.
This measures ``FbdView.update`` per state change in each mode (free-body, each
interpretation preset, and any other mode, where it must cost next to nothing),
next to ``ArmSceneView.update`` (the arm, drawn in every mode) and ``recompute``
measured here too. The app's budget is under 2 ms of server time per update in
total, so the free-body view should stay within a small multiple of the arm view.
"""

from __future__ import annotations

import contextlib
import io
import math
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import viser

from app.features.fbd import EXPLODED_OPTION, FbdView, preset_state
from app.physics.interpretation import PRESETS
from app.state import ArmState, ViewOptions, recompute
from app.views.scene import ArmSceneView


def states(mode_view: ViewOptions, n: int) -> list[ArmState]:
    """A slider drag: θ2 and θ̇1 change a little on every step."""
    out = []
    for k in range(n):
        out.append(
            ArmState(
                q=(0.5, 0.3 + 0.01 * k),
                qd=(1.0 + 0.02 * k, -0.5),
                qdd=(0.4, 0.8),
                view=mode_view,
            )
        )
    return out


def per_update_ms(server, view, sequence: list[ArmState], derived: list) -> float:  # type: ignore[no-untyped-def]
    """Median time (ms) of one update inside an atomic block, as the session runs it.

    One warm-up pass first; consecutive states differ, so nothing is skipped.
    """
    for s, d in zip(sequence, derived, strict=True):
        with server.atomic():
            view.update(s, d, None)
    times = []
    for s, d in zip(sequence, derived, strict=True):
        t0 = time.perf_counter()
        with server.atomic():
            view.update(s, d, None)
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def main() -> None:
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        n = 200
        fbd = ViewOptions(mode="fbd")
        drag = states(fbd, n)
        derived = [recompute(s) for s in drag]
        t0 = time.perf_counter()
        for s in drag:
            recompute(s)
        recompute_ms = 1e3 * (time.perf_counter() - t0) / n

        arm_view = ArmSceneView(server.scene, drag[0])
        fbd_view = FbdView(server.scene, reach=1.4)
        # Alternate two drags so every update really changes the drawing.
        forward = drag
        backward = list(reversed(drag))
        derived_back = list(reversed(derived))
        arm_ms = per_update_ms(server, arm_view, forward + backward, derived + derived_back)

        rows = [("recompute (physics, all views share it)", recompute_ms)]
        rows.append(("ArmSceneView.update (baseline)", arm_ms))
        fbd_ms = per_update_ms(server, fbd_view, forward + backward, derived + derived_back)
        rows.append(("FbdView.update, free-body mode", fbd_ms))
        exploded = [s.replace(view=s.view.with_option(EXPLODED_OPTION, True)) for s in drag]
        ex_derived = [recompute(s) for s in exploded]
        rows.append(
            (
                "FbdView.update, exploded",
                per_update_ms(
                    server, fbd_view, exploded + exploded[::-1], ex_derived + ex_derived[::-1]
                ),
            )
        )
        for preset in PRESETS:
            seq = [preset_state(s, preset) for s in drag]
            # preset_state fixes the rates; vary θ2 only, which still moves every vector.
            seq_derived = [recompute(s) for s in seq]
            rows.append(
                (
                    f"FbdView.update, interpretation:{preset}",
                    per_update_ms(
                        server, fbd_view, seq + seq[::-1], seq_derived + seq_derived[::-1]
                    ),
                )
            )
        arm_mode = [s.replace(view=ViewOptions(mode="arm")) for s in drag]
        arm_derived = [recompute(s) for s in arm_mode]
        rows.append(
            (
                "FbdView.update, arm mode (hidden)",
                per_update_ms(server, fbd_view, arm_mode, arm_derived),
            )
        )
        width = max(len(name) for name, _ in rows)
        print(f"{'per state change':<{width}}  {'ms':>7}  {'× arm view':>10}")
        for name, ms in rows:
            ratio = ms / arm_ms if arm_ms > 0 else math.nan
            print(f"{name:<{width}}  {ms:7.3f}  {ratio:10.2f}")
    finally:
        with contextlib.redirect_stdout(io.StringIO()):
            server.stop()


if __name__ == "__main__":
    main()
