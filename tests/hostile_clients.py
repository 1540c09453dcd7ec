"""Hostile websocket clients for tests and benchmarks, in a process of their own.

    python tests/hostile_clients.py PORT [--clients 60] [--seconds 20] [--rate 200]
                                         [--mode mixed|flood|updates|churn] [--churn 500]

``mixed``: each client connects (one camera message, as a browser), learns its own
slider uuids from what the server sends, then at about ``--rate`` messages a
second sends what a hostile script would: NaN, inf, strings and lists for its
sliders, ``update_cb`` replacements, camera messages with strings and NaN,
share-URL requests, bytes that are not msgpack, and bursts of camera messages far
over the server's message rate. ``flood``: one kind only, strings where numbers
belong, as fast as the rate allows. ``updates``: only well-formed updates that
pass every check (finite numbers inside each slider's range), so each one runs a
callback on the server; the attack on viser's shared callback pool. ``churn``:
``--churn`` connects that each send a camera message and close at once.

It prints one line of counts at the end. It only ever connects to 127.0.0.1.
A separate process, so the attack does not share the GIL with the test that
measures an honest client.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import math
import random
import sys
import time
from typing import Any

import msgspec
import viser
import zstandard

SUBPROTOCOL = f"viser-v{viser.__version__}"
CAMERA: dict[str, Any] = {
    "type": "ViewerCameraMessage",
    "wxyz": (1.0, 0.0, 0.0, 0.0),
    "position": (0.0, 0.0, 5.0),
    "fov": 0.7,
    "near": 0.01,
    "far": 1000.0,
    "image_height": 800,
    "image_width": 1280,
    "look_at": (0.0, 0.0, 0.0),
    "up_direction": (0.0, 1.0, 0.0),
}
JUNK: list[Any] = [math.nan, math.inf, -math.inf, "1e5", "abc", [1.0, 2.0], None, True,
                   -1e300, "x" * 20_000, {"a": 1}]  # fmt: skip


def encode(message: dict[str, Any]) -> bytes:
    return msgspec.msgpack.encode(message)


async def _connect(port: int) -> Any:
    from websockets.asyncio.client import connect

    return await connect(
        f"ws://127.0.0.1:{port}/",
        subprotocols=[SUBPROTOCOL],  # type: ignore[list-item]
        max_size=None,
        open_timeout=60,
        ping_interval=None,
        compression=None,
    )


async def _read_uuids(
    ws: Any, uuids: list[str], stop: asyncio.Event, ranges: dict[str, tuple[float, float]]
) -> None:
    """Collect the uuids of the sliders and number boxes the server gives this client
    (and the range of each slider)."""
    decompressor = zstandard.ZstdDecompressor()
    with contextlib.suppress(Exception):
        while not stop.is_set():
            raw = await ws.recv()
            if not isinstance(raw, bytes) or len(raw) < 16:
                continue
            size = int.from_bytes(raw[0:8], "little")
            compressed = int.from_bytes(raw[8:16], "little")
            inner = decompressor.decompress(raw[16 : 16 + compressed], max_output_size=size)
            for message in msgspec.msgpack.decode(inner).get("messages", ()):
                if message.get("type") in ("GuiSliderMessage", "GuiNumberMessage"):
                    uuids.append(str(message.get("uuid")))
                props = message.get("props") or {}
                low, high = props.get("min"), props.get("max")
                if message.get("type") == "GuiSliderMessage" and all(
                    isinstance(x, (int, float)) and math.isfinite(x) for x in (low, high)
                ):
                    ranges[str(message.get("uuid"))] = (float(low), float(high))


async def hostile(
    port: int, seconds: float, rate: float, mode: str, seed: int, counts: dict[str, int]
) -> None:
    rng = random.Random(seed)
    ws = None
    for _ in range(120):  # as an attacker would: retry while new sessions are refused
        try:
            ws = await _connect(port)
            break
        except Exception:
            counts["refused"] = counts.get("refused", 0) + 1
            await asyncio.sleep(0.5)
    if ws is None:
        return
    stop = asyncio.Event()
    uuids: list[str] = []
    ranges: dict[str, tuple[float, float]] = {}
    reader = asyncio.create_task(_read_uuids(ws, uuids, stop, ranges))
    camera = encode(CAMERA)
    sent = 0
    try:
        await ws.send(camera)
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            target = rng.choice(uuids) if uuids else "no-such-uuid"
            kind = {"flood": 0, "updates": -1}.get(mode, rng.randrange(8))
            batch: list[bytes] = []
            if kind == -1:
                if ranges:
                    slider = rng.choice(sorted(ranges))
                    low, high = ranges[slider]
                    value = rng.uniform(low, high)
                    message = {"type": "GuiUpdateMessage", "uuid": slider}
                    batch.append(encode({**message, "updates": {"value": value}}))
                else:
                    await asyncio.sleep(0.05)
            elif kind == 0:
                value = "12.5" if mode == "flood" else rng.choice(JUNK)
                batch.append(encode({"type": "GuiUpdateMessage", "uuid": target,
                                     "updates": {"value": value}}))  # fmt: skip
            elif kind == 1:
                batch.append(encode({"type": "GuiUpdateMessage", "uuid": target,
                                     "updates": {"update_cb": [], "value": 1.0}}))  # fmt: skip
            elif kind == 2:
                batch.append(encode({**CAMERA, "position": ["a", "b", "c"]}))
            elif kind == 3:
                batch.append(encode({**CAMERA, "fov": math.nan}))
            elif kind == 4:
                batch.append(encode({"type": "ShareUrlRequest"}))
            elif kind == 5:
                batch.append(b"\xc1\x00garbage")
            elif kind == 6:
                batch.extend([camera] * 100)  # a burst far over the message rate
            else:
                batch.append(encode({"type": "GuiUpdateMessage", "uuid": target,
                                     "updates": {"value": rng.uniform(-1e9, 1e9)}}))  # fmt: skip
            for frame in batch:
                await ws.send(frame)
            sent += len(batch)
            if batch:
                await asyncio.sleep(len(batch) / rate)
    except Exception:
        counts["closed by the server"] = counts.get("closed by the server", 0) + 1
    finally:
        counts["sent"] = counts.get("sent", 0) + sent
        stop.set()
        reader.cancel()
        with contextlib.suppress(BaseException):
            await reader
        with contextlib.suppress(Exception):
            await ws.close()


async def churn(port: int, n: int, counts: dict[str, int]) -> None:
    camera = encode(CAMERA)
    for _ in range(n):
        try:
            ws = await _connect(port)
        except Exception:
            counts["refused"] = counts.get("refused", 0) + 1
            continue
        with contextlib.suppress(Exception):
            await ws.send(camera)
            await ws.close()
        counts["connected"] = counts.get("connected", 0) + 1


async def main_async(args: argparse.Namespace) -> dict[str, int]:
    counts: dict[str, int] = {}
    if args.mode == "churn":
        await churn(args.port, args.churn, counts)
    else:
        await asyncio.gather(
            *(
                hostile(args.port, args.seconds, args.rate, args.mode, k, counts)
                for k in range(args.clients)
            )
        )
    return counts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("port", type=int)
    parser.add_argument("--clients", type=int, default=60)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--rate", type=float, default=200.0, help="messages a second per client")
    parser.add_argument("--mode", choices=("mixed", "flood", "updates", "churn"), default="mixed")
    parser.add_argument("--churn", type=int, default=500)
    args = parser.parse_args(argv)
    counts = asyncio.run(main_async(args))
    print(" ".join(f"{k}={v}" for k, v in sorted(counts.items())), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
