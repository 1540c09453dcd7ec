"""A plain (non-editable) install finds its lessons and assets from any directory."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from browser_support import REPO_ROOT


def test_wheel_install_ships_lessons_and_assets(tmp_path: Path) -> None:
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)], check=True)
    python = venv / "bin" / "python"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    subprocess.run(
        [str(python), "-m", "pip", "install", "--quiet", "--no-deps", str(REPO_ROOT)],
        cwd=tmp_path,
        env=env,
        check=True,
        timeout=600,
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    code = (
        "import app, app.resources as r\n"
        "print(app.__file__)\n"
        "print(r.data_dir('lessons'))\n"
        "print(r.data_dir('assets'))\n"
    )
    done = subprocess.run(
        [str(python), "-c", code], cwd=elsewhere, env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    package_file, lessons, assets = (Path(line) for line in done.stdout.split())
    assert venv in package_file.parents  # the installed copy, not the checkout
    assert venv in lessons.parents and venv in assets.parents
    assert sorted(p.name for p in lessons.glob("*.toml")) == sorted(
        p.name for p in (REPO_ROOT / "lessons").glob("*.toml")
    )
    assert (assets / "README.md").is_file()
    assert (assets / "screenshot.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    script = venv / "bin" / "robot-dynamics-lab"
    helped = subprocess.run(
        [str(script), "--help"], cwd=elsewhere, env=env, capture_output=True, text=True
    )
    assert helped.returncode == 0 and "--port" in helped.stdout
