"""``robot-dynamics-lab check-robot PATH``: every shipped robot passes, bad files are explained."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from app.cli import main as cli_main
from app.robots import robot_names, robot_path
from app.robots.check import main as check_main


@pytest.mark.parametrize("name", robot_names(include_extra=False))
def test_every_shipped_robot_passes(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli_main(["check-robot", str(robot_path(name))]) == 0
    out = capsys.readouterr().out
    assert "OK:" in out and "error" not in out and "note" not in out


def test_a_shipped_robot_can_be_named(capsys: pytest.CaptureFixture[str]) -> None:
    assert check_main(["scara"]) == 0
    assert "quill (prismatic)" in capsys.readouterr().out


def _copy(tmp_path: Path, name: str) -> Path:
    shutil.copytree(robot_path(name).parent, tmp_path / name)
    return tmp_path / name / f"{name}.urdf"


def test_problems_are_explained_with_link_and_field(tmp_path, capsys) -> None:
    path = _copy(tmp_path, "elbow3")
    text = path.read_text()
    # a negative mass on the forearm, a missing mesh on the turret
    text = text.replace('<mass value="1.2"/>', '<mass value="-1.2"/>')
    text = text.replace("meshes/turret.obj", "meshes/missing.obj")
    path.write_text(text)
    assert check_main([str(path)]) == 1
    out = capsys.readouterr().out
    assert "error: link 'forearm': inertial/mass must be > 0 kg (got -1.2)" in out
    assert (
        "error: link 'turret': visual[0]/geometry/mesh filename 'meshes/missing.obj' does not exist"
        in out
    )
    assert "2 problem(s)" in out


def test_an_inertia_that_is_not_the_drawn_shape_gets_a_note(tmp_path, capsys) -> None:
    path = _copy(tmp_path, "planar3")
    text = path.read_text().replace('<mass value="1.5"/>', '<mass value="1.5"/><!-- -->', 1)
    # scale the second link's tensor: still physical, but not the tensor of its box
    start = text.index('<link name="link2">')
    end = text.index("</link>", start)
    body = text[start:end].replace('izz="', 'izz="1').replace('iyy="', 'iyy="1')
    path.write_text(text[:start] + body + text[end:])
    assert check_main([str(path)]) == 0
    out = capsys.readouterr().out
    assert "note: link 'link2': inertial differs from the mass properties of its visual mesh" in out


def test_unreadable_files_and_usage(tmp_path, capsys) -> None:
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot")
    assert check_main([str(bad)]) == 1
    assert "not a readable URDF" in capsys.readouterr().out
    assert check_main([str(tmp_path / "none.urdf")]) == 1
    assert "no such file" in capsys.readouterr().out
    assert check_main([]) == 2
