"""Benchmark the Simulate tab's server work per frame (run by hand).

    python bench/simulate_frames.py

Starts the app in this process with its default features, connects one websocket
client, and times on the server, per mode:

- baseline: ``session.update(q, qd, qdd)`` alone, the normal path every view redraws on
  (measured in the same run, with the same states);
- a frame: the playhead moved 1/30 s, the same session update, plus the Simulate
  readouts (time, energy panel, ghost arm);
- the plots: both torque charts (and the error chart) sent, done on every third frame.

It prints medians, the frame's ratio to the baseline, and the share of one core a
playing browser costs at 30 frames per second.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from browser_support import RawViserClient

from app.config import AppConfig
from app.features.simulate import CHART_EVERY, FRAME_HZ, feature_of
from app.server import start
from app.simulation import SimSettings

FRAMES = 300


def main() -> None:
    app = start(AppConfig(port=0, verbose=False))
    app.wait_ready()
    client = RawViserClient(f"http://127.0.0.1:{app.port}")
    try:
        deadline = time.monotonic() + 30.0
        while not app.sessions and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(1.0)
        session = next(iter(app.sessions.values()))
        feature = feature_of(session)
        assert feature is not None, "the Simulate feature is not installed"
        print(f"server time per frame, median of {FRAMES} ({FRAME_HZ:g} frames/s while playing)")
        for mode in ("zero", "pd", "computed", "trajectory"):
            feature.set_settings(SimSettings(mode=mode))
            feature.back_to_start()
            time.sleep(0.3)
            player = feature.player
            assert player is not None
            frame, charts, bare = [], [], []
            for _ in range(FRAMES):
                while (request := player.request()) is not None:
                    player.accept(request, request.compute())
                with session.lock:
                    t0 = time.perf_counter()
                    with session.batch():
                        player.advance(1.0 / FRAME_HZ)
                        feature._push(charts=False)
                    t1 = time.perf_counter()
                    with session.batch():
                        feature._draw_charts()
                    t2 = time.perf_counter()
                    # baseline: the same update through the session alone
                    sample = player.sample()
                    feature._pushing = True
                    try:
                        nudged = (sample.q_shown[0] + 1e-7, sample.q_shown[1])
                        t3 = time.perf_counter()
                        session.update(q=nudged, qd=sample.qd, qdd=sample.qdd)
                        t4 = time.perf_counter()
                    finally:
                        feature._pushing = False
                frame.append(t1 - t0)
                charts.append(t2 - t1)
                bare.append(t4 - t3)
            f, c, b = (1e3 * statistics.median(x) for x in (frame, charts, bare))
            per_second = FRAME_HZ * (f + c / CHART_EVERY) / 1e3
            print(
                f"  {mode:10s}: frame {f:5.2f} ms = {f / b:4.2f}x the bare update ({b:4.2f} ms); "
                f"plots {c:5.2f} ms; one playing browser: {100 * per_second:4.1f}% of a core"
            )
            feature.pause()
    finally:
        client.close()
        app.stop()


if __name__ == "__main__":
    main()
