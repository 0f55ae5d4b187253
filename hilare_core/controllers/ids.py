"""Kernel ids of the control laws (the first entry of a law row)."""

KANAYAMA_ID = 0
PURE_PURSUIT_ID = 1
REGULATED_PURE_PURSUIT_ID = 2
TURN_THEN_GO_ID = 3
