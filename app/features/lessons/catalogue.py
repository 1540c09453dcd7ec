"""The lessons every browser shares: the catalogue (lessons, load errors, progress store,
``--lesson``), built once when the server starts."""

from __future__ import annotations

import logging
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from app.features.lessons.loader import LessonError, find_lesson, load_all
from app.features.lessons.model import (
    Lesson,
)
from app.features.lessons.progress import (
    ProgressStore,
    default_store_path,
)
from app.features.lessons.sandbox import check_executor
from app.protocols import LabAPI

# --------------------------------------------------------------------------- catalogue

log = logging.getLogger(__name__)


@dataclass
class Catalogue:
    """What every browser shares: the lessons, their load errors, the store, the options."""

    lessons: tuple[Lesson, ...]
    errors: tuple[LessonError, ...]
    store: ProgressStore
    start_lesson: Lesson | None = None
    notices: list[str] = field(default_factory=list)
    executor: ThreadPoolExecutor = field(default_factory=check_executor)


def _lessons_dir() -> Path:
    explicit = os.environ.get("RDL_LESSONS_DIR")
    if explicit:
        return Path(explicit).expanduser()
    from app.resources import data_dir

    return data_dir("lessons")


def build_catalogue(
    directory: Path | None = None,
    store_path: Path | str | None = None,
    lesson: str | None = None,
    *,
    store: Any = None,
) -> Catalogue:
    """Load the lessons and open the store (``store``: one made already, such as the
    Redis store of a cluster). Problems are reported, never fatal."""
    lessons, errors = load_all(directory if directory is not None else _lessons_dir())
    notices: list[str] = []
    path = Path(store_path) if store_path is not None else default_store_path()
    if store is None:
        try:
            store = ProgressStore(path)
        except Exception as exc:  # an unwritable data directory must not stop the class
            notices.append(
                f"Progress cannot be saved ({path}: {exc}); answers are kept only until the "
                "server stops."
            )
            store = ProgressStore(":memory:")
    start = None
    if lesson is not None:
        start = find_lesson(lessons, lesson)
        if start is None:
            known = ", ".join(x.lesson_id for x in lessons)
            notices.append(f"There is no lesson called “{lesson}” (lessons: {known}).")
    return Catalogue(lessons, errors, store, start, notices)


def _shared(app: LabAPI) -> Any:
    """The shared progress store: PostgreSQL with ``--db``, else Redis with ``--redis``
    (progress then follows a student to any worker, on any machine), else None (the
    SQLite file)."""
    db_url = getattr(app.config, "db_url", None)
    if db_url:
        from app.cluster.pgstore import PostgresProgressStore

        try:
            return PostgresProgressStore(str(db_url))
        except Exception as exc:  # PostgreSQL away at start: this machine's file instead
            log.warning("lesson progress stays on this machine (%s)", exc)
            return None
    url = getattr(app.config, "redis_url", None)
    if not url:
        return None
    from app.cluster.bus import Bus
    from app.cluster.progress import RedisProgressStore

    try:
        if getattr(app, "bus", None) is None:
            app.bus = Bus(url)
        return RedisProgressStore(app.bus.client)
    except Exception as exc:  # Redis away at start: this machine's file instead
        log.warning("lesson progress stays on this machine (Redis: %s)", exc)
        return None
