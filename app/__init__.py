"""Robot Dynamics Lab: Newton-Euler manipulator dynamics, live in the browser."""

__version__ = "0.1.0"
