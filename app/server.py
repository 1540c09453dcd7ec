"""The viser server: start it fast, then give every browser its own Session.

Start-up order matters (the spawn-to-HTTP time is measured): only viser and this
module are imported before the server answers. The sessions' modules (trimesh for
the meshes, the panels, installed features) are imported in a background thread
right after; a browser that connects before that finishes waits for it.
"""

from __future__ import annotations

import contextlib
import io
import logging
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import viser

from app.config import AppConfig

if TYPE_CHECKING:
    from app.session import Session

__all__ = ["LabApp", "serve", "start"]

log = logging.getLogger(__name__)

_WARM_UP_TIMEOUT_S = 120.0

# Initial camera, world frame (x right, y up, z out of the screen): in front of the arm.
CAMERA_POSITION = (0.25, 0.3, 5.2)
CAMERA_LOOK_AT = (0.25, 0.3, 0.0)
CAMERA_FOV_RAD = 0.7  # about 40 degrees: little perspective, close to a textbook drawing


class LabApp:
    """A running server: the viser server, the config, and one Session per browser."""

    def __init__(self, config: AppConfig, server: viser.ViserServer) -> None:
        self.config = config
        self.server = server
        self.sessions: dict[int, Session] = {}
        self.feature_errors: list[str] = []
        self._hooks: list[Callable[[Session], None]] = []
        self._gone: set[int] = set()
        self._lock = threading.Lock()
        self._core_ready = threading.Event()  # sessions can be built
        self._ready = threading.Event()  # ... and every feature is installed
        self._warm_up_error: BaseException | None = None
        self.fatal_error: str | None = None
        """Set when a feature that must run (one whose exception has ``fatal``) failed:
        ``serve`` then stops with exit code 1 and no browser gets the app."""
        self.exercise_hold: Callable[[Session], tuple[str, int, str] | None] | None = None
        """Set by a feature that asks a lesson exercise itself (the lecture's polls):
        for a session, the (lesson id, 0-based step, note HTML) whose exercise its
        lesson tab keeps closed now, or None. Tabs re-read it in ``refresh_hold()``."""

    # ------------------------------------------------------------------ public API

    @property
    def port(self) -> int:
        """The port actually in use."""
        return self.server.get_port()

    @property
    def url(self) -> str:
        """The address to open on this computer."""
        from app.config import url_host

        return f"http://{url_host(self.config.host)}:{self.port}"

    def on_session(self, hook: Callable[[Session], None]) -> Callable[[Session], None]:
        """Call ``hook(session)`` for every new browser, after its default UI is built."""
        with self._lock:
            self._hooks.append(hook)
            existing = list(self.sessions.values())
        for session in existing:
            self._run_hook(hook, session)
        return hook

    def wait_ready(self, timeout: float | None = _WARM_UP_TIMEOUT_S) -> bool:
        """Block until the session modules are loaded and every feature is installed.

        Browsers do not wait for the features: a session is built as soon as the
        core modules are loaded, and a feature installed later reaches the sessions
        that already exist through ``on_session``.
        """
        return self._ready.wait(timeout)

    def stop(self) -> None:
        """Close every session and stop the server."""
        with self._lock:
            sessions = list(self.sessions.values())
            self.sessions.clear()
        for session in sessions:
            session.close()
        with contextlib.redirect_stdout(io.StringIO()):
            self.server.stop()

    # ------------------------------------------------------------------ internals

    def _warm_up(self) -> None:
        try:
            # the session pulls in trimesh and the views
            import app.session
            import app.views.controls
            import app.views.panels
            import app.views.scene  # noqa: F401
            from app.features import DEFAULT_FEATURES, load_feature

            self._core_ready.set()
            specs = self.config.features if self.config.features is not None else DEFAULT_FEATURES
            for spec in specs:
                try:
                    load_feature(spec)(self)
                except Exception as exc:
                    if getattr(exc, "fatal", False):  # a guard or a feature asked for
                        self.fatal_error = str(exc)
                        raise
                    message = f"feature {spec} was not installed: {exc}"
                    self.feature_errors.append(message)
                    log.exception(message)
                    if self.config.verbose:
                        print(f"warning: {message}", file=sys.stderr, flush=True)
        except BaseException as exc:  # reported to every browser that connects
            self._warm_up_error = exc
            if self.fatal_error is None:
                log.exception("start-up failed")
        finally:
            self._core_ready.set()
            self._ready.set()

    def _run_hook(self, hook: Callable[[Session], None], session: Session) -> None:
        try:
            hook(session)
        except Exception:
            log.exception("session hook %r failed", hook)

    def _connect(self, client: viser.ClientHandle) -> None:
        if not self._core_ready.wait(_WARM_UP_TIMEOUT_S) or self._warm_up_error is not None:
            client.gui.add_markdown(
                "**Robot Dynamics Lab could not start.** See the terminal for the error."
            )
            return
        from app.session import Session

        session = Session(client, config=self.config, app=self)
        done = 0
        while True:
            # Run every hook registered so far, then register the session in the same
            # critical section that finds no more hooks: a hook registered after that
            # reaches this session through on_session's replay, so none is missed.
            with self._lock:
                pending = self._hooks[done:]
                if not pending:
                    gone = client.client_id in self._gone
                    self._gone.discard(client.client_id)
                    if not gone:
                        self.sessions[client.client_id] = session
                    break
            for hook in pending:
                self._run_hook(hook, session)
            done += len(pending)
        if gone:  # the browser left while its session was being built
            session.close()

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            session = self.sessions.pop(client.client_id, None)
            if session is None:
                self._gone.add(client.client_id)
        if session is not None:
            session.close()


def _refuse_share_url(server: viser.ViserServer) -> None:
    """A browser may ask the server to open a public tunnel; a classroom server refuses."""
    from viser import _messages

    ws = server._websock_server

    def refuse(client_id: int, _message: object) -> None:
        log.warning("refused a share-URL request from client %s", client_id)

    for message_cls in (_messages.ShareUrlRequest, _messages.ShareUrlDisconnect):
        with contextlib.suppress(AssertionError, KeyError):
            ws.unregister_handler(message_cls)
        ws.register_handler(message_cls, refuse)


def start(config: AppConfig) -> LabApp:
    """Start the server (answering HTTP on return) and load the rest in the background."""
    with contextlib.redirect_stdout(io.StringIO()):  # viser prints its own banner
        server = viser.ViserServer(host=config.host, port=config.port, verbose=False)
    _refuse_share_url(server)
    server.scene.set_up_direction("+y")
    server.initial_camera.position = CAMERA_POSITION
    server.initial_camera.look_at = CAMERA_LOOK_AT
    server.initial_camera.up = (0.0, 1.0, 0.0)
    server.initial_camera.fov = CAMERA_FOV_RAD
    app = LabApp(config, server)
    server.on_client_connect(app._connect)
    server.on_client_disconnect(app._disconnect)
    threading.Thread(target=app._warm_up, name="rdl-warm-up", daemon=True).start()
    return app


def _lan_addresses() -> list[str]:
    """This computer's IPv4 addresses other than loopback (best effort, no traffic)."""
    try:
        addresses = socket.gethostbyname_ex(socket.gethostname())[2]
    except OSError:
        return []
    return sorted({a for a in addresses if not a.startswith("127.")})


def _announce(app: LabApp) -> None:
    config = app.config
    port = app.port
    if config.port not in (0, port):
        print(f"Port {config.port} is busy, so the app uses port {port} instead.", flush=True)
    print(f"Robot Dynamics Lab is ready: open {app.url}", flush=True)
    if config.host in ("0.0.0.0", "", "::"):
        addresses = _lan_addresses()
        if addresses:
            shown = ", ".join(f"http://{a}:{port}" for a in addresses)
            print(f"Students on the same network open: {shown}", flush=True)
        else:
            print(f"Students open http://<this computer's IP address>:{port}", flush=True)
    print("Press Ctrl-C to stop.", flush=True)


def serve(config: AppConfig) -> int:
    """Run until Ctrl-C (or SIGTERM); return the process exit code."""
    try:
        app = start(config)
    except OSError as exc:
        print(f"error: could not start the server on {config.host}:{config.port}: {exc}")
        return 1
    if config.worker_id is not None:  # started by app.cluster.supervisor
        print(f"RDL-WORKER-READY port={app.port}", flush=True)
    elif config.verbose:
        _announce(app)
    stop = threading.Event()
    code = 0

    def on_signal(_signum: int, _frame: Any) -> None:
        stop.set()

    with contextlib.suppress(ValueError):  # not in the main thread
        signal.signal(signal.SIGTERM, on_signal)
    try:
        while not stop.wait(0.2):
            if app.fatal_error is not None:
                print(f"error: {app.fatal_error}", file=sys.stderr, flush=True)
                code = 1
                break
    except KeyboardInterrupt:
        pass
    finally:
        if config.verbose:
            print("\nStopping...", flush=True)
        started = time.perf_counter()
        app.stop()
        if config.verbose:
            print(f"Stopped ({time.perf_counter() - started:.1f} s).", flush=True)
    return code
