"""Start-up time: spawn to the first HTTP answer, the app against a bare viser server.

Both are started the same way (a new Python process on 127.0.0.1, polled with
HTTP GET every 5 ms until it answers 200), alternately, several times each.

Usage: python bench/startup.py [--runs N]
Target: the app's median at most 4x the bare server's.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from browser_support import free_port, stop_process  # noqa: E402

BARE = """
import sys, time, viser
viser.ViserServer(host="127.0.0.1", port=int(sys.argv[1]), verbose=False)
while True:
    time.sleep(1.0)
"""
TARGET = 4.0


def time_to_http(cmd: list[str], port: int, timeout: float = 60.0) -> float:
    url = f"http://127.0.0.1:{port}/"
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        while time.perf_counter() - t0 < timeout:
            try:
                with urllib.request.urlopen(url, timeout=1.0) as response:
                    if response.status == 200:
                        return time.perf_counter() - t0
            except OSError:
                pass
            time.sleep(0.005)
        raise TimeoutError(f"{cmd} did not answer within {timeout} s")
    finally:
        stop_process(proc)  # type: ignore[arg-type]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    bare, app = [], []
    for _ in range(args.runs):
        port = free_port()
        bare.append(time_to_http([sys.executable, "-c", BARE, str(port)], port))
        port = free_port()
        app.append(time_to_http([sys.executable, "-m", "app", "--port", str(port)], port))
    b, a = statistics.median(bare), statistics.median(app)
    print(f"startup: spawn -> HTTP 200, {args.runs} runs each")
    print(f"  bare viser server: median {b:.3f} s  ({', '.join(f'{x:.2f}' for x in bare)})")
    print(f"  the app:           median {a:.3f} s  ({', '.join(f'{x:.2f}' for x in app)})")
    verdict = "PASS" if a / b <= TARGET else "FAIL"
    print(f"  ratio {a / b:.2f} (target <= {TARGET}) {verdict}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
