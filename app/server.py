"""The viser server: start it fast, then give every browser its own Session.

Start-up order matters (the spawn-to-HTTP time is measured): only viser and this
module are imported before the server answers. The sessions' modules (trimesh for
the meshes, the panels, installed features) are imported in a background thread
right after; a browser that connects before that finishes waits for it.

Every server, plain or lecture, is guarded from its first request: the request
gate (app.access: Host and Origin checks, new sessions per address, messages per
connection) and the message guard (app.features.lecture.guard). If a viser internal they
need is missing, ``start`` raises ``ViserCompatError`` and ``serve`` exits with
a message instead of serving unguarded (app.viser_compat).

Session builds run on a pool of their own, ``MAX_BUILDS_IN_FLIGHT`` at a time, not
on viser's shared callback threads: a loop of connects that leave at once queues
builds there, and each build first checks that its browser is still connected
(and again between its steps), so a build for a socket that is gone costs almost
nothing and an honest student's callbacks never wait behind hundreds of builds.
"""

from __future__ import annotations

import contextlib
import io
import logging
import math
import queue
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import TYPE_CHECKING, Any

import viser

from app.access import Access
from app.config import AppConfig
from app.viser_compat import ViserCompatError, start_viser

if TYPE_CHECKING:
    from app.session import Session

__all__ = ["MAX_BUILDS_IN_FLIGHT", "LabApp", "serve", "start"]

log = logging.getLogger(__name__)

_WARM_UP_TIMEOUT_S = 120.0
MAX_BUILDS_IN_FLIGHT = 2
"""Sessions built at once (the machine has few cores; a build is CPU work)."""
BUILD_SETTLE_S = 0.1
"""How long a new connection must stay before its page is built. A loop of connects
that close at once (issue 12's churn) then costs handshakes only: measured, 55 of
500 such connects started a build (some 46 ms of CPU each, 2.5 s in all) before
their socket was seen to close. A browser opening the page waits 0.1 s more."""
TRIM_DELAY_S = 3.0
SWITCH_INTERVAL_S = 1.0
"""Least time between two arm switches of one browser (the "Arm" chooser)."""
GIL_SWITCH_S = 0.0005
"""CPython's GIL switch interval in the server (its default is 5 ms). A slider move
passes the GIL between viser's event loop and a callback thread several times; while
another thread computes (a session build, another student's recompute) each pass could
wait the full interval. The server's work is short callbacks, so little is lost."""

# Initial camera, world frame (x right, y up, z out of the screen): in front of the arm.
CAMERA_POSITION = (0.25, 0.3, 5.2)
CAMERA_LOOK_AT = (0.25, 0.3, 0.0)
CAMERA_FOV_RAD = 0.7  # about 40 degrees: little perspective, close to a textbook drawing


class LabApp:
    """A running server: the viser server, the config, and one Session per browser."""

    def __init__(
        self,
        config: AppConfig,
        server: viser.ViserServer,
        *,
        access: Access | None = None,
        guard: Any = None,
    ) -> None:
        self.config = config
        self.server = server
        self.access = access
        """The request gate (Host/Origin checks, rate limits); None for a bare server."""
        self.guard = guard
        """The message guard (app.lecture.guard.MessageGuard) of every connection."""
        self.builds_dropped = 0
        """Session builds skipped because the browser had left (for tests and benches)."""
        self._builder = ThreadPoolExecutor(MAX_BUILDS_IN_FLIGHT, thread_name_prefix="rdl-build")
        self._settling: queue.SimpleQueue[tuple[float, viser.ClientHandle] | None] = (
            queue.SimpleQueue()
        )  # new connections, oldest first, until BUILD_SETTLE_S has passed
        threading.Thread(target=self._settle, name="rdl-build-settle", daemon=True).start()
        self._trim_timer: threading.Timer | None = None
        self.sessions: dict[int, Session] = {}
        self.rooms: dict[int, Any] = {}
        """Browsers that show a general arm (app.features.robot.RobotRoom), by client id."""
        self._switching: set[int] = set()
        self._last_switch: dict[int, float] = {}
        self.switches_refused = 0
        """Arm switches dropped because the browser asked again too soon (for tests)."""
        self.custom_robot: tuple[str, Any, Any] | None = None
        """(name, SerialArm, path) of the ``--robot`` file, loaded and checked at start."""
        self.feature_errors: list[str] = []
        self._hooks: list[Callable[[Session], object]] = []
        self._room_hooks: list[Callable[[Any, Any], object]] = []
        self._lesson_places: dict[int, Any] = {}  # see take_lesson_place
        self._gone: set[int] = set()  # left while their session was being built
        self._building: set[int] = set()
        self._lock = threading.Lock()
        self._core_ready = threading.Event()  # sessions can be built
        self._ready = threading.Event()  # ... and every feature is installed
        self._warm_up_error: BaseException | None = None
        self.fatal_error: str | None = None
        """Set when a feature that must run (one whose exception has ``fatal``) failed:
        ``serve`` then stops with exit code 1 and no browser gets the app."""
        # shared services the features install (app.protocols.LabAPI), None until then
        self.lessons: Any = None  # the lesson catalogue (app.features.lessons.tab)
        self.lessons_loader: Any = None  # the thread that loads it
        self.bus: Any = None  # a cluster's Redis bus (app.cluster.bus)
        self.state_sync: Any = None  # each browser's state in Redis (app.cluster.sync)
        self.lecture: Any = None  # the lecture of --lecture (app.features.lecture.setup)
        self.lecture_prepared: Any = None
        self.lesson_arm: Any = None  # the lecture's hooks for the lessons tab
        self.lesson_tab_ready: Any = None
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

    def on_session(self, hook: Callable[[Session], object]) -> Callable[[Session], object]:
        """Call ``hook(session)`` for every new browser, after its default UI is built."""
        with self._lock:
            self._hooks.append(hook)
            existing = list(self.sessions.values())
        for session in existing:
            self._run_hook(hook, session)
        return hook

    def on_room(self, hook: Callable[[Any, Any], object]) -> Callable[[Any, Any], object]:
        """Call ``hook(room, lesson_place)`` for every robot room built from now on;
        ``lesson_place`` is what ``switch_arm`` was given (None when the room was
        opened without a lesson)."""
        with self._lock:
            self._room_hooks.append(hook)
        return hook

    def take_lesson_place(self, client_id: int) -> Any:
        """The lesson place a ``switch_arm`` to the 2-link house carried for this
        browser (once; None if there is none): its lessons tab opens it."""
        with self._lock:
            return self._lesson_places.pop(client_id, None)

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
        self._settling.put(None)
        self._builder.shutdown(wait=False, cancel_futures=True)
        with self._lock:
            if self._trim_timer is not None:
                self._trim_timer.cancel()
        with contextlib.redirect_stdout(io.StringIO()):
            self.server.stop()

    def connected(self, client_id: int) -> bool:
        """True while the browser ``client_id`` is connected (viser forgets it first thing
        when its socket closes)."""
        with self._lock:
            if client_id in self._gone:
                return False
        return client_id in self.server.get_clients()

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

    def _run_hook(self, hook: Callable[[Session], object], session: Session) -> None:
        try:
            hook(session)
        except Exception:
            log.exception("session hook %r failed", hook)

    def _connect(self, client: viser.ClientHandle) -> None:
        """viser's connect callback (on its shared threads): queue the build and return
        (it starts once the connection has stayed ``BUILD_SETTLE_S``)."""
        with self._lock:
            self._building.add(client.client_id)
        self._settling.put((time.monotonic() + BUILD_SETTLE_S, client))

    def _settle(self) -> None:
        """One thread: hand each new connection to the build pool once it has stayed
        ``BUILD_SETTLE_S`` (the queue is in order of arrival, so in order of due time);
        a connection that has gone by then is dropped without a build."""
        while True:
            item = self._settling.get()
            if item is None:  # stopping
                return
            due, client = item
            wait = due - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            try:
                if not self._hand_over(client):
                    return  # stopping
            except Exception:  # this thread must live on, or no page is ever built again
                log.exception("starting the build of client %s failed", client.client_id)

    def _hand_over(self, client: viser.ClientHandle) -> bool:
        """Submit ``client``'s build, or drop it if the browser has left; False once the
        pool has shut down."""
        if not self.connected(client.client_id):
            self._forget_build(client.client_id)
            self._drop_build()
            return True
        try:
            self._builder.submit(self._build, client)
        except RuntimeError:  # stopping
            self._forget_build(client.client_id)
            return False
        return True

    def _build(self, client: viser.ClientHandle) -> None:
        try:
            self._build_session(client)
        except Exception:  # the pool would keep it quiet
            log.exception("building the page of client %s failed", client.client_id)
        finally:
            self._forget_build(client.client_id)

    def _forget_build(self, client_id: int) -> None:
        """The build of ``client_id`` is over (done, dropped or never started)."""
        with self._lock:
            self._building.discard(client_id)
            self._gone.discard(client_id)

    def _drop_build(self) -> None:
        with self._lock:
            self.builds_dropped += 1
        self._trim_later()

    def switch_arm(self, client: viser.ClientHandle, key: str, lesson: Any = None) -> bool:
        """Show ``key`` (a robot name, or the lecture's "lecture2") in this browser: its
        GUI and scene are dropped and the other house is built, off viser's threads.

        ``lesson`` (an ``app.features.lessons.model.LessonPlace``) opens that lesson step in the
        new house. False when the switch was refused (one at a time, at most one a
        ``SWITCH_INTERVAL_S``); the page then stays as it is."""
        now = time.monotonic()
        with self._lock:
            # One switch at a time per browser, and a pause between them: a page
            # rebuild is real work on a shared pool, and a hostile client could ask
            # for hundreds a second.
            last = self._last_switch.get(client.client_id, -math.inf)
            refused = client.client_id in self._switching or now - last < SWITCH_INTERVAL_S
            if refused:
                self.switches_refused += 1
                current = self.sessions.get(client.client_id) or self.rooms.get(client.client_id)
            else:
                self._switching.add(client.client_id)
                self._last_switch[client.client_id] = now
        if refused:
            if current is not None:  # the chooser goes back to the arm that is shown
                self._show_current_arm(current)
            return False
        try:
            self._builder.submit(self._switch_once, client, key, lesson)
        except RuntimeError:  # stopping
            with self._lock:
                self._switching.discard(client.client_id)
            return False
        return True

    def _switch_once(self, client: viser.ClientHandle, key: str, lesson: Any = None) -> None:
        try:
            self._switch(client, key, lesson)
        except Exception:
            log.exception("switching client %s to %r failed", client.client_id, key)
        finally:
            with self._lock:
                self._switching.discard(client.client_id)

    def _switch(self, client: viser.ClientHandle, key: str, lesson: Any = None) -> None:
        client_id = client.client_id
        try:
            self._load_arm(key)
        except Exception as exc:  # unknown name, missing extra, bad file: say so, keep all
            log.info("arm %r refused: %s", key, exc)
            with self._lock:
                current = self.sessions.get(client_id) or self.rooms.get(client_id)
            notify = getattr(client, "add_notification", None)
            if callable(notify):
                notify(title=f"Cannot open {key}", body=str(exc), with_close_button=True)
            if current is not None:
                self._show_current_arm(current)
            return
        with self._lock:
            session = self.sessions.pop(client_id, None)
            room = self.rooms.pop(client_id, None)
            self._building.add(client_id)
        try:
            for old in (session, room):
                if old is not None:
                    old.close()
            with client.atomic():
                client.gui.reset()
                client.scene.reset()
                if key == "lecture2":  # the 2-link house's view: y up, in front of the arm
                    client.scene.set_up_direction("+y")
                    client.camera.up_direction = (0.0, 1.0, 0.0)
                    client.camera.position = CAMERA_POSITION
                    client.camera.look_at = CAMERA_LOOK_AT
            with self._lock:
                if lesson is not None and key == "lecture2":
                    self._lesson_places[client_id] = lesson
                else:
                    self._lesson_places.pop(client_id, None)
            self._build_session(client, arm=key, lesson=lesson)
        finally:
            self._forget_build(client_id)

    @staticmethod
    def _show_current_arm(page: Any) -> None:
        """Put a page's "Arm" chooser back on the arm it shows."""
        features = getattr(page, "features", None) or {}
        chooser = features.get("arm_chooser") or getattr(page, "chooser", None)
        if chooser is not None:
            chooser.value = getattr(page, "key", "lecture2")

    def load_arm(self, key: str) -> Any:
        """The SerialArm called ``key`` (None for the lecture's own 2-link house): a
        shipped robot, or the ``--robot`` file. ValueError for an unknown name."""
        return self._load_arm(key)

    def _load_arm(self, key: str) -> Any:
        """The SerialArm called ``key`` (None for the lecture's own 2-link house)."""
        if key == "lecture2":
            return None
        if self.custom_robot is not None and key == self.custom_robot[0]:
            return self.custom_robot[1]
        from app.robots import load_robot

        return load_robot(key)

    def _build_room(self, client: viser.ClientHandle, key: str, lesson: Any = None) -> None:
        from app.features.robot import RobotRoom, arm_choices

        arm = self._load_arm(key)
        if self.custom_robot is not None and key == self.custom_robot[0]:
            path = self.custom_robot[2]
        else:
            from app.robots import robot_path

            path = robot_path(key)
        lecture = bool(self.config.lecture)  # the class shares one arm: no chooser
        room = RobotRoom(
            client,
            arm,
            key,
            urdf_path=path,
            choices=() if lecture else arm_choices(self),
            on_choose=None if lecture else (lambda choice: self.switch_arm(client, choice)),
        )
        with self._lock:
            hooks = list(self._room_hooks)
        for hook in hooks:
            try:
                hook(room, lesson)
            except Exception:
                log.exception("a robot room hook failed")
        connected = self.connected(client.client_id)
        with self._lock:
            if connected and client.client_id not in self._gone:
                self.rooms[client.client_id] = room
                return
        room.close()

    def _build_session(
        self, client: viser.ClientHandle, arm: str | None = None, lesson: Any = None
    ) -> None:
        if not self._core_ready.wait(_WARM_UP_TIMEOUT_S) or self._warm_up_error is not None:
            client.gui.add_markdown(
                "**Robot Dynamics Lab could not start.** See the terminal for the error."
            )
            return
        client_id = client.client_id
        if not self.connected(client_id):
            self._drop_build()
            return
        arm = arm if arm is not None else self.config.arm
        if arm != "lecture2":
            self._build_room(client, arm, lesson)
            return
        from app.session import BuildCancelled, Session

        try:
            session = Session(
                client, config=self.config, app=self, alive=lambda: self.connected(client_id)
            )
        except BuildCancelled:
            self._drop_build()
            return
        done = 0
        left = False
        while True:
            # Run every hook registered so far, then register the session in the same
            # critical section that finds no more hooks: a hook registered after that
            # reaches this session through on_session's replay, so none is missed.
            with self._lock:
                pending = self._hooks[done:]
                if not pending:
                    left = left or client_id in self._gone
                    if not left:
                        self.sessions[client_id] = session
                    break
            if not self.connected(client_id):
                left = True  # the browser left: skip the remaining hooks
                done += len(pending)
                continue
            for hook in pending:
                self._run_hook(hook, session)
            done += len(pending)
        if left:  # the browser left while its session was being built
            session.close()
            self._drop_build()

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self._lesson_places.pop(client.client_id, None)
            session = self.sessions.pop(client.client_id, None)
            room = self.rooms.pop(client.client_id, None)
            self._last_switch.pop(client.client_id, None)
            if session is None and room is None and client.client_id in self._building:
                self._gone.add(client.client_id)
        if session is not None:
            session.close()
        if room is not None:
            room.close()
        self._trim_later()

    def _trim_later(self) -> None:
        """Once browsers stop leaving for a few seconds, give freed memory back to the system.

        A session's memory is freed when it closes, but glibc keeps the pages (and
        its per-thread arenas fragment), so without this a server keeps the
        high-water mark of a flood or of hundreds of sessions for good.
        """
        with self._lock:
            if self._trim_timer is not None:
                self._trim_timer.cancel()
            self._trim_timer = threading.Timer(TRIM_DELAY_S, malloc_trim)
            self._trim_timer.daemon = True
            self._trim_timer.start()


def malloc_trim() -> None:
    """Collect garbage and return free heap memory to the system (glibc; elsewhere a no-op)."""
    import ctypes
    import ctypes.util
    import gc

    gc.collect()
    name = ctypes.util.find_library("c")
    if not name:
        return
    try:
        trim = ctypes.CDLL(name).malloc_trim
    except (OSError, AttributeError):
        return
    trim.argtypes = [ctypes.c_size_t]
    trim(0)


def start(config: AppConfig) -> LabApp:
    """Start the server (answering HTTP on return) and load the rest in the background.

    Raises OSError when the address cannot be used, ViserCompatError when the guards
    cannot be installed on this viser (the server is not left running then).
    """
    from app.features.lecture.guard import MessageGuard, check_frame

    sys.setswitchinterval(GIL_SWITCH_S)
    bound: list[viser.ViserServer] = []
    access = Access(
        config.host,
        port=lambda: bound[0].get_port() if bound else config.port,
        public_hosts=config.public_hosts,
        front_port=_front_port(config),
    )
    access.frame_check = check_frame
    server = start_viser(config.host, config.port, access.gate)
    bound.append(server)
    guard = MessageGuard(server)
    try:
        guard.install()
    except ViserCompatError:
        with contextlib.redirect_stdout(io.StringIO()):
            server.stop()
        raise
    server.scene.set_up_direction("+y")
    server.initial_camera.position = CAMERA_POSITION
    server.initial_camera.look_at = CAMERA_LOOK_AT
    server.initial_camera.up = (0.0, 1.0, 0.0)
    server.initial_camera.fov = CAMERA_FOV_RAD
    app = LabApp(config, server, access=access, guard=guard)
    if config.robot_path is not None:
        from pathlib import Path

        from app.physics import SerialArm

        path = Path(config.robot_path)
        app.custom_robot = (config.arm, SerialArm.from_urdf(path), path)
    server.on_client_connect(app._connect)
    server.on_client_disconnect(app._disconnect)
    threading.Thread(target=app._warm_up, name="rdl-warm-up", daemon=True).start()
    return app


def _front_port(config: AppConfig) -> int | None:
    """The port of the supervisor's nginx in front of a worker (None otherwise)."""
    if config.worker_id is None or not config.public_address:
        return None
    tail = config.public_address.rsplit(":", 1)[-1]
    return int(tail) if tail.isdigit() else None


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
    except ViserCompatError as exc:
        print(f"error: the server was not started, because it could not be guarded: {exc}")
        return 1
    if config.worker_id is not None:  # started by app.cluster.supervisor
        # Ready once every feature is installed: nginx must not send the presenter
        # link to a worker whose lecture has not registered its key exchange yet.
        app.wait_ready()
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
