"""Hilare: the Kanayama waypoint controller on a stepper-driven differential-drive robot.

Reproduces Mathew & Hiremath (2018), Engineering 4(4). Units are mm, s, rad.
"""

__version__ = "0.1.0"
