"""Robot Dynamics Lab: Newton-Euler manipulator dynamics, live in the browser."""

from app import _moved

__version__ = "0.1.0"

_moved.install()  # app.lessons and app.lecture, the features' old addresses
