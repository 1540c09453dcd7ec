"""One lecture: who presents, who follows, the mirror, the polls and the guards.

``Lecture.join(session)`` is the per-browser hook. A session whose websocket
carried the presenter key gets a ``PresenterPanel``; every other one a
``StudentPanel``. Both are followers of the mirror (a second presenter window
stays in step with the first; a reloaded presenter page picks the lecture up
where it was), but only presenters publish.

Following rules (docs/lecture.md):
- students follow by default; "Explore on my own" detaches, "Follow the
  presenter" re-follows and takes the presenter's current state at once;
- touching any control (a slider, a box, a lesson step button...) while following
  detaches first (the guard sees the message before viser applies it), so a
  student's input and the mirror never fight; answering the lesson's exercise
  (its box, Check, choices, Hint, Show solution) is not touching; a move made
  before the browser has joined the lecture makes it join exploring;
- a lesson exercise is posed on the arm the student sees: following, the
  presenter's (``lesson_arm``); exploring, the student's own;
- any other change of a following student's state (a feature restoring a saved
  position) is undone by giving the student the presenter's state again;
- the presenter's "Release the class" detaches the whole class, "Follow me" brings
  everybody back.
"""

from __future__ import annotations

import html
import logging
import threading
import uuid
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Literal

from app.features.lecture import lessons_link
from app.features.lecture.guard import MessageGuard
from app.features.lecture.keys import PresenterKeys
from app.features.lecture.mirror import (
    Follower,
    LectureSnapshot,
    LessonPosition,
    Mirror,
    MirroredState,
)
from app.features.lecture.polls import LessonQuestion, PollBoard, lesson_questions, lesson_step
from app.features.lecture.presenter import PresenterPanel
from app.features.lecture.store import PollStore
from app.features.lecture.student import StudentPanel
from app.protocols import LabAPI, SessionAPI
from app.state import ArmState
from app.views.framing import is_page_report

__all__ = ["Lecture", "Mode"]

log = logging.getLogger(__name__)

Mode = Literal["follow", "explore"]
TRIM_DELAY_S = 3.0
_BANNER_DELAY_S = 0.3
_GATE_LOCK = threading.Lock()  # creates a lecture's NewIdGate once (Lecture.identify)
_EARLY_TOUCH_LIMIT = 10_000
"""At most this many not-yet-joined browsers are remembered as having moved first."""


class _PresenterFollower(Follower):
    """A presenter window in the mirror: never detaches, never gets its own changes back."""

    def wants(self, snapshot: LectureSnapshot | None) -> bool:
        return super().wants(snapshot) and (snapshot is None or snapshot.source != self.client_id)


_STUDENT_HOLD = (
    "This question is the class poll now: answer it in the poll card. The lesson's own "
    "check, hints and solution come back after the reveal."
)
_PRESENTER_HOLD = (
    "The class answers this question as a poll now. The lesson's check, hints and "
    "solution come back after you reveal the answer or close the poll."
)


class Lecture:
    """The room. Create it, then ``install()`` (guards, mirror thread, session hook)."""

    def __init__(
        self,
        app: LabAPI,
        *,
        key: str,
        store: PollStore,
        name: str,
        student_url: str,
        presenter_url: str,
        local_only: bool = False,
        announce: Any = None,
    ) -> None:
        self.app = app
        self.keys = PresenterKeys(key, lambda: app.port)
        self._announce = announce
        """``announce(text)``: print a line on the lecturer's terminal (None: say nothing)."""
        self.store = store
        self.name = name
        self.student_url = student_url
        self.presenter_url = presenter_url
        self.local_only = local_only
        self.mode: Mode = "follow"
        guard = getattr(app, "guard", None)
        self.guard: MessageGuard = guard if guard is not None else MessageGuard(app.server)
        self.mirror = Mirror(LectureSnapshot(_initial_state(app), None, 0))
        self.executor = ThreadPoolExecutor(max_workers=4, thread_name_prefix="rdl-lecture")
        self.polls = PollBoard(
            store,
            store.lecture(name),
            identify=self.identify,
            schedule=self._submit,
            on_change=self._polls_changed,
        )
        self._lock = threading.RLock()
        self.students: dict[int, StudentPanel] = {}
        self.presenters: dict[int, PresenterPanel] = {}
        self._followers: dict[int, Follower] = {}
        self._camera: dict[str, Any] | None = None
        self._banner_timer: threading.Timer | None = None
        self._trim_timer: threading.Timer | None = None
        self._questions: list[LessonQuestion] | None = None
        self._stopped = threading.Event()
        self._touched_early: set[int] = set()
        self.relay: Any = None
        """With several workers (app.cluster.lecture): tells the others of the class
        mode, the shared camera and poll changes made here."""

    # ------------------------------------------------------------------ lifecycle

    @property
    def key(self) -> str:
        """The presenter key the current presenter link carries."""
        return self.keys.key

    def install(self) -> None:
        """Guard the server, start the mirror and give every browser its panel."""
        self.guard.install()
        access = getattr(self.app, "access", None)
        if access is None:
            raise RuntimeError("lecture mode needs the request gate (app.access)")
        access.routes["/presenter/"] = self.keys.http_handler
        self.guard.set_roles(self.keys.credential, self._on_input)
        self.app.exercise_hold = self.exercise_hold
        self.app.lesson_arm = self.lesson_arm
        self.app.lesson_tab_ready = self.lesson_tab_ready
        self.mirror.start()
        self.app.on_session(self.join)
        on_room = getattr(self.app, "on_room", None)
        if callable(on_room):  # --lecture --arm NAME: every browser is a robot room
            on_room(lambda room, _place: self.join(room))

    def stop(self) -> None:
        """Stop the mirror and the workers, close the poll file."""
        self._stopped.set()
        if self.relay is not None:
            self.relay.stop()
        self.mirror.stop()
        self.executor.shutdown(wait=False, cancel_futures=True)
        self.store.close()

    def _submit(self, fn: Any) -> None:
        try:
            self.executor.submit(_logged, fn)
        except RuntimeError:  # shutting down
            pass

    # ------------------------------------------------------------------ joining

    def join(self, session: SessionAPI) -> None:
        """Per-browser hook: a presenter panel or a student panel."""
        client_id = session.client.client_id
        self.guard.adopt(session.client)
        panel: PresenterPanel | StudentPanel
        follower: Follower
        if self.guard.is_presenter(client_id):
            presenter = PresenterPanel(self, session)
            panel = presenter
            follower = _PresenterFollower(session, apply_lesson=self.apply_lesson)
            with self._lock:
                self.presenters[client_id] = presenter
            self.polls.watch(session, presenter.refresh_poll)
            log.info("presenter joined (client %s)", client_id)
            self._presenters_changed()
        else:
            student = StudentPanel(self, session)
            panel, follower = student, student.follower
            with self._lock:
                self.students[client_id] = student
                touched = client_id in self._touched_early
                self._touched_early.discard(client_id)
            if self.mode == "explore" or touched:
                follower.set_following(False)
        follower.personalise = lessons_link.personal_state
        with self._lock:
            self._followers[client_id] = follower
        session.add_view(panel, draw=False)
        self.mirror.add(follower)
        self._banners_changed()

    def leave(self, panel: PresenterPanel | StudentPanel) -> None:
        """A browser left (its session is closing)."""
        client_id = panel.session.client.client_id
        with self._lock:
            self.students.pop(client_id, None)
            was_presenter = self.presenters.pop(client_id, None) is not None
            self._touched_early.discard(client_id)
            follower = self._followers.pop(client_id, None)
        if follower is not None:
            self.mirror.remove(follower)
        if was_presenter:
            self._presenters_changed()
        self.polls.forget(panel.session)
        self._banners_changed()
        self._trim_later()

    # ------------------------------------------------------------------ presenters

    def local_counts(self) -> tuple[int, int, int]:
        """(students, following, presenter windows) connected to this process."""
        students, following = self.counts()
        with self._lock:
            return students, following, len(self.presenters)

    def class_counts(self) -> tuple[int, int, int]:
        """(students, following, presenter windows) of the whole class: with several
        workers, every live worker's counts (``relay.census``), else this process's."""
        if self.relay is not None:
            students, following, presenters = self.relay.census()
            return int(students), int(following), int(presenters)
        return self.local_counts()

    def _presenters_changed(self) -> None:
        """Tell every presenter window how many presenters there are (on every worker)."""

        def redraw() -> None:
            with self._lock:
                panels = list(self.presenters.values())
            count = self.class_counts()[2] if panels else 0
            for panel in panels:
                try:
                    panel.refresh_presenters(max(count, len(panels)))
                except Exception:
                    log.exception("redrawing the presenters notice failed")

        self._submit(redraw)

    def census_changed(self) -> None:
        """Another worker's counts changed (``relay``): redraw the banners and notice."""
        self._banners_changed()
        self._presenters_changed()

    def revoke_other_presenters(self, panel: PresenterPanel) -> str:
        """A new presenter key; every presenter but ``panel`` loses its rights now.

        The other presenters' connections are closed, so their pages reconnect as
        students (their cookies no longer count). ``panel``'s own cookie keeps
        working. The new link is printed on the terminal. Returns the new key.
        """
        me = panel.session.client.client_id
        old = self.keys.key
        key = self.keys.revoke_others(self.guard.presenter_credential(me))
        self.presenter_url = self.presenter_url.replace(old, key)
        with self._lock:
            others = [cid for cid in self.presenters if cid != me]
        for client_id in others:
            self.guard.demote(client_id)
            from app.viser_compat import close_client

            close_client(self.app.server, client_id, "presenter rights revoked")
        if self.relay is not None:
            self.relay.presenters_revoked(self.guard.presenter_credential(me))
        log.warning(
            "presenter key revoked by client %s; %d other presenter(s) dropped", me, len(others)
        )
        if self._announce is not None:
            self._announce(
                "Presenter key revoked: the other presenters are students now. New presenter "
                f"link (keep it private): {self.presenter_url}"
            )
        return key

    def drop_presenters_without_rights(self) -> None:
        """After another worker revoked the key: presenters here whose cookie stopped
        counting become students (their pages reconnect)."""
        from app.viser_compat import close_client

        with self._lock:
            here = list(self.presenters)
        for client_id in here:
            if not self.keys.valid(self.guard.presenter_credential(client_id)):
                self.guard.demote(client_id)
                close_client(self.app.server, client_id, "presenter rights revoked")

    # ------------------------------------------------------------------ publishing

    def publish(self, session: SessionAPI, state: ArmState) -> None:
        """A presenter's session drew ``state``: it becomes the lecture's state, with
        the lesson step the state carries (``ArmState.lesson``; a robot room's page
        carries none). A presenter window that has not yet been given the lecture's
        state (it is still loading its own saved step) does not move the class's step."""
        follower = self._followers.get(session.client.client_id)
        if follower is not None and follower.mirroring:
            return  # a second presenter window being brought in step
        position: LessonPosition | bool | None = lessons_link.position_in(state)
        if follower is None or follower.applied_version < 0:
            position = False  # keep the class's step
        self.mirror.publish(state, position, source=session.client.client_id)

    def apply_lesson(self, session: SessionAPI, position: LessonPosition | None) -> None:
        """Mirror hook: open the presenter's lesson step in a follower's lesson tab."""
        lessons_link.apply_position(session, position)

    def show_lesson_step(self, session: SessionAPI, lesson_id: str, step: int) -> None:
        """Open a lesson step on the presenter's screen (a poll about it is being asked)."""
        with session.lock:
            lessons_link.apply_position(session, LessonPosition(lesson_id, step))
            self.publish(session, session.state)

    def exercise_hold(self, session: SessionAPI) -> tuple[str, int, str] | None:
        """``app.exercise_hold``: while a poll asks a lesson step, that step's exercise
        stays closed in every lesson tab (one place to answer, no early feedback)."""
        poll = self.polls.current
        if poll is None or not poll.accepting:
            return None
        asked = lesson_step(poll)
        if asked is None:
            return None
        note = _PRESENTER_HOLD if session.client.client_id in self.presenters else _STUDENT_HOLD
        return asked[0], asked[1], f"<strong>Class poll.</strong> {html.escape(note)}"

    def _polls_changed(self, poll: Any, relay: bool = True) -> None:
        if relay and self.relay is not None:
            self.relay.polls_changed()
        with self._lock:
            sessions = [p.session for p in self.presenters.values()]
            sessions += [s.session for s in self.students.values()]
        answer_of = self.polls.store.answer_of
        for session in sessions:
            self._submit(lambda s=session: lessons_link.after_poll(s, poll, answer_of))

    def lesson_questions(self) -> list[LessonQuestion]:
        """The multiple-choice exercises of the loaded lessons (computed once)."""
        if self._questions is None:
            self._questions = lesson_questions(lessons_link.catalogue_lessons(self.app))
        return self._questions

    # ------------------------------------------------------------------ following

    def lesson_arm(self, session: SessionAPI) -> str | None:
        """``app.lesson_arm``: the seed of the class's arm for a browser that shows the
        class's arm (a presenter, or a student who follows), else None.

        A lesson exercise is posed on the arm its student sees: following, that is the
        presenter's arm, the same for everybody (as a poll is); exploring, the
        student's own randomised one (app.features.lessons.tab).
        """
        client_id = session.client.client_id
        with self._lock:
            presenting = client_id in self.presenters
            student = self.students.get(client_id)
        if presenting or (student is not None and student.follower.following):
            return f"lecture|{self.name}"
        return None

    def set_following(self, student: StudentPanel, following: bool) -> None:
        """A student's button: follow again (at once) or explore alone.

        Exploring, an open randomised exercise moves to the student's own arm (on
        the card and on screen); following again, it is posed on the presenter's.
        """
        follower = student.follower
        if follower.set_following(following):
            if following:
                self._give_camera(student.session)
                self.mirror.poke()
            else:
                lessons_link.pose_own_arm(student.session)
            self._banners_changed()

    def detach_on_touch(self, student: StudentPanel) -> None:
        """The student touched a control while following: detach before it applies.

        Runs on viser's event loop, so only the flag is set here; the banner is
        redrawn on a worker.
        """
        follower = student.follower
        if not follower.following:
            return
        follower.following = False  # a plain store: the mirror checks it under the lock
        self._submit(lambda: self._after_detach(student))

    def _after_detach(self, student: StudentPanel) -> None:
        with student.session.lock:
            if not student.follower.following:
                student.refresh()
        self._banners_changed()

    def lesson_tab_ready(self, session: SessionAPI) -> None:
        """``app.lesson_tab_ready``: the session's lesson tab knows its student now, so
        a follower is given the presenter's lesson step again (it may have joined
        before the tab could take it)."""
        follower = self._followers.get(session.client.client_id)
        if follower is not None and follower.following:
            self.resync(follower)

    def resync(self, follower: Follower) -> None:
        """Give a following session the presenter's state again."""
        follower.applied_version = -1
        follower.forget_lesson()
        self.mirror.poke()

    def set_mode(self, mode: Mode, *, relay: bool = True) -> None:
        """The presenter's "Follow me" (everybody follows) or "Release the class" (nobody).

        ``relay`` is False for a mode another worker's presenter chose.
        """
        if mode not in ("follow", "explore"):
            raise ValueError(f"mode must be 'follow' or 'explore' (got {mode!r})")
        if relay and self.relay is not None:
            self.relay.mode_changed(mode)
        with self._lock:
            self.mode = mode
            students = list(self.students.values())
        for student in students:
            with student.session.lock:
                changed = student.follower.set_following(mode == "follow")
                if not changed:
                    student.refresh()
            if mode == "follow":
                self._give_camera(student.session)
            elif changed:
                lessons_link.pose_own_arm(student.session)
        self.mirror.poke()
        self._banners_changed(now=True)

    def share_camera(self, camera: Any) -> None:
        """Give every following student the presenter's current 3D view."""
        view = {
            "position": tuple(float(x) for x in camera.position),
            "look_at": tuple(float(x) for x in camera.look_at),
            "up_direction": tuple(float(x) for x in camera.up_direction),
            "fov": float(camera.fov),
        }
        if self.relay is not None:
            self.relay.camera_shared(view)
        self.share_view(view)

    def share_view(self, view: dict[str, Any]) -> None:
        """Give every following student the 3D view ``view`` (position, look_at,
        up_direction, fov), as ``share_camera`` does with a camera."""
        with self._lock:
            self._camera = view
            students = [s for s in self.students.values() if s.follower.following]
        for student in students:
            self._submit(lambda s=student: self._give_camera(s.session))

    def _give_camera(self, session: SessionAPI) -> None:
        view = self._camera
        if view is None or session.closed:
            return
        camera = session.client.camera
        with session.client.atomic():
            camera.fov = view["fov"]
            camera.up_direction = view["up_direction"]
            camera.position = view["position"]
            camera.look_at = view["look_at"]
        session.client.flush()

    # ------------------------------------------------------------------ input

    def _on_input(self, client_id: int, widget_uuid: str) -> None:
        if is_page_report(widget_uuid):
            return  # the page writing its own window size is not a student's touch
        student = self.students.get(client_id)
        if student is None:
            # The page is up but the browser has not joined the lecture yet: its first
            # move is its own, so it joins exploring (see ``join``) rather than have
            # the mirror overwrite the move under a "Following" banner.
            if not self.guard.is_presenter(client_id):
                with self._lock:
                    if len(self._touched_early) >= _EARLY_TOUCH_LIMIT:
                        self._touched_early.clear()  # pages that never joined
                    self._touched_early.add(client_id)
            return
        if widget_uuid in lessons_link.answer_uuids(student.session):
            return  # answering the lesson's exercise is not leaving the presenter
        student.input(widget_uuid)

    def _trim_later(self) -> None:
        """Once students stop leaving for a few seconds, hand freed memory back.

        Hundreds of sessions come and go in a lecture; their memory is freed, but
        glibc keeps the pages (and its per-thread arenas fragment), so the process
        would keep the high-water mark for the rest of the lecture.
        """
        with self._lock:
            if self._trim_timer is not None:
                self._trim_timer.cancel()
            self._trim_timer = threading.Timer(TRIM_DELAY_S, _malloc_trim)
            self._trim_timer.daemon = True
            self._trim_timer.start()

    # ------------------------------------------------------------------ banners

    def counts(self) -> tuple[int, int]:
        """(students connected, students following)."""
        with self._lock:
            students = list(self.students.values())
        return len(students), sum(1 for s in students if s.follower.following)

    def _banners_changed(self, *, now: bool = False) -> None:
        if now:
            self._redraw_banners()
            return
        with self._lock:
            if self._banner_timer is not None:
                return
            self._banner_timer = threading.Timer(_BANNER_DELAY_S, self._redraw_banners)
            self._banner_timer.daemon = True
            self._banner_timer.start()

    def _redraw_banners(self) -> None:
        with self._lock:
            self._banner_timer = None
            presenters = list(self.presenters.values())
        if not presenters:
            return
        students, following, _ = self.class_counts()
        for panel in presenters:
            try:
                with panel.session.batch():
                    panel.refresh_banner(students, following)
            except Exception:
                log.exception("redrawing the presenter banner failed")

    # ------------------------------------------------------------------ polls

    def identify(self, session: SessionAPI) -> str:
        """A stable id of the student's browser (blocking; run it on a worker).

        The same id as the lessons use (local storage key ``rdl-student``), so a
        reload or a restarted server finds the student's answers again. A browser
        without local storage gets an id for this connection only. An id this
        lecture has not seen before must pass the per-address gate
        (``app.features.lecture.identity.NewIdGate``), which raises ``IdentityRefused``.
        """
        sid = self._browser_id(session)
        from app.features.lecture.identity import (
            DEFAULT_NEW_IDS_PER_MINUTE,
            NewIdGate,
            client_address,
        )

        with _GATE_LOCK:
            gate = getattr(self, "_id_gate", None)
            if gate is None:
                per_minute = getattr(
                    self.app.config, "lecture_new_ids_per_minute", DEFAULT_NEW_IDS_PER_MINUTE
                )
                lecture_id = self.polls.lecture_id
                gate = NewIdGate(int(per_minute), lambda s: self.store.has_student(lecture_id, s))
                self._id_gate = gate
        address = client_address(self.app.server, session.client.client_id)
        gate.admit(sid, address)
        return sid

    def _browser_id(self, session: SessionAPI) -> str:
        # One id per browser, shared with the lessons tab (``app.features.lessons.student_id``:
        # asking the browser separately made two ids, and it kept only one).
        from app.features.lessons.student_id import browser_id

        found = browser_id(session)
        if found is None:  # the browser left while it was asked
            return f"connection-{uuid.uuid4().hex}"
        return found.student_id

    def export_csv(self) -> str:
        """Every answer of this lecture as CSV text."""
        return self.store.export_csv_text([self.name])


def _initial_state(app: LabAPI) -> MirroredState:
    """The state the class starts from: the default of the lecture's arm (the 2-link
    arm, or the one ``--arm``/``--robot`` names; a robot room is the page then)."""
    key = getattr(app.config, "arm", "lecture2")
    load = getattr(app, "load_arm", None)
    if key == "lecture2" or not callable(load):
        return ArmState.default()
    from app.features.robot.model import RobotState

    return RobotState.default(load(key))


def _malloc_trim() -> None:
    """Return free heap memory to the system (glibc only; elsewhere nothing happens)."""
    import ctypes
    import ctypes.util
    import gc

    gc.collect()
    name = ctypes.util.find_library("c")
    if not name:
        return
    try:
        libc = ctypes.CDLL(name)
        trim = libc.malloc_trim
    except (OSError, AttributeError):
        return
    trim.argtypes = [ctypes.c_size_t]
    trim(0)


def _logged(fn: Any) -> None:
    try:
        fn()
    except Exception:
        log.exception("lecture task failed")
