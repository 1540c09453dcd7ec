"""Any serial arm: the robot room, and the "Arm" chooser that leads to it.

- ``--arm NAME`` (a shipped robot: planar3, elbow3, scara, arm6; ur5 and panda with
  the ``[robots]`` extra) or ``--robot PATH.urdf`` opens every browser on that arm.
- The "Arm" chooser, in the 2-link house and in the room, switches one browser's arm
  without a restart: the server drops that browser's GUI and scene and builds the
  other house (``LabApp.switch_arm``).
- In lecture mode the class shares one arm, so there is no chooser; ``--lecture
  --arm NAME`` mirrors the presenter's room into every student's (docs/lecture.md).

Feature entry point ``app.features.robot:install`` (app/features/__init__.py).
"""

from __future__ import annotations

from typing import Any

from app.features.robot.room import ARM_LABEL, RobotRoom
from app.protocols import LabAPI, SessionAPI

__all__ = ["ARM_LABEL", "LECTURE_ARM", "RobotRoom", "arm_choices", "install"]

LECTURE_ARM = "lecture2"
"""The chooser's name for the lecture's 2-link arm (the lab's own house)."""


def arm_choices(app: LabAPI) -> tuple[str, ...]:
    """What the chooser offers: the registry's robots, and a ``--robot`` file's name."""
    from app.robots import robot_names

    names = list(robot_names(include_extra=True))
    custom = getattr(app, "custom_robot", None)
    if custom is not None and custom[0] not in names:
        names.append(custom[0])
    return tuple(names)


def install(app: LabAPI) -> None:
    """Give every 2-link browser the "Arm" chooser (not in lecture mode)."""
    if app.config.lecture:
        return

    def on_session(session: SessionAPI) -> None:
        gui = session.gui
        with session.lock:
            chooser = gui.add_dropdown(
                ARM_LABEL,
                arm_choices(app),
                initial_value=LECTURE_ARM,
                hint="Open another serial arm: the five terms of eq. 13 for n joints",
                order=-1.0,
            )

        def chosen(_event: Any) -> None:
            choice = str(chooser.value)
            if choice != LECTURE_ARM:
                app.switch_arm(session.client, choice)

        chooser.on_update(chosen)
        session.features["arm_chooser"] = chooser

    app.on_session(on_session)
