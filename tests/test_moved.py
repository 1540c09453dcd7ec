"""The features that moved into app/features/ keep their old import paths: the same
module objects (one copy of their state), and the public API ``app.lessons.check_answer``."""

from __future__ import annotations

import importlib
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize(
    ("old", "new"),
    [
        ("app.lessons", "app.features.lessons"),
        ("app.lessons.student_id", "app.features.lessons.student_id"),
        ("app.lessons.exercises", "app.features.lessons.exercises"),
        ("app.lecture", "app.features.lecture"),
        ("app.lecture.mirror", "app.features.lecture.mirror"),
    ],
)
def test_an_old_path_is_the_same_module(old: str, new: str) -> None:
    assert importlib.import_module(old) is importlib.import_module(new)


def test_the_public_checker_keeps_its_name() -> None:
    from app.lessons import check_answer as old

    from app.features.lessons import check_answer as new

    assert old is new


def test_a_fresh_interpreter_imports_the_old_path_first() -> None:
    code = (
        "import app.lessons.tab as a, app.features.lessons.tab as b, sys;"
        "assert a is b and a.__name__ == 'app.features.lessons.tab';"
        "assert sys.modules['app.lessons.tab'] is a; print('ok')"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120
    )
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr


def test_the_apps_own_code_imports_the_new_paths() -> None:
    old = re.compile(r"^\s*(from|import) app\.(lessons|lecture)\b", re.M)
    offenders = [
        str(path.relative_to(ROOT))
        for folder in ("app", "tests", "bench")
        for path in (ROOT / folder).rglob("*.py")
        if path.name != "test_moved.py" and old.search(path.read_text(encoding="utf-8"))
    ]
    assert offenders == []


def test_an_unknown_name_below_an_old_path_still_fails_to_import() -> None:
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("app.lessons.no_such_module")
