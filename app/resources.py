"""Locate the data that ships with the package (lessons, assets).

A wheel carries them as ``app/_data/{lessons,assets}``; an editable install or a
source checkout keeps them at the project's top level beside ``app/``.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent


def data_dir(name: str) -> Path:
    """Return the directory of shipped data called ``name`` ("lessons" or "assets")."""
    for candidate in (_PACKAGE_DIR / "_data" / name, _PACKAGE_DIR.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"shipped data directory {name!r} not found next to {_PACKAGE_DIR}")
