"""The look-ahead (goal) point on the waypoint polyline and its arc curvature (Coulter 1992).

Pure pursuit (Coulter, "Implementation of the Pure Pursuit Path Tracking Algorithm",
CMU-RI-TR-92-01) steers along the circular arc through the robot that ends at a point of the
path one look-ahead distance L away; see docs/controllers.md.
"""

from __future__ import annotations

import math

from hilare_core.controllers.jit import law_jit


@law_jit
def lookahead_point(x_mm, y_mm, waypoints, k, seg_ux, seg_uy, seg_len, lookahead_mm):
    """(x, y) [mm] of the first point ahead on segments k, k+1, ... at distance L from the robot.

    Segment j runs from waypoint j-1 along (seg_ux[j], seg_uy[j]) for seg_len[j] mm. On segment
    j the point is A + s·u with s the larger root of |A + s·u - P| = L; when s passes the
    segment's end the end point lies inside the circle and the search moves to segment j+1; past
    the last waypoint the point is the goal. When the circle does not reach segment k ahead of
    the robot (the robot is more than L from the path), the point is waypoint k.
    """
    n_wp = waypoints.shape[0]
    for j in range(k, n_wp):
        ax = waypoints[j - 1, 0]
        ay = waypoints[j - 1, 1]
        dx = ax - x_mm
        dy = ay - y_mm
        b = seg_ux[j] * dx + seg_uy[j] * dy
        disc = b * b - (dx * dx + dy * dy - lookahead_mm * lookahead_mm)
        if disc < 0.0:
            break
        s = -b + math.sqrt(disc)
        if s < 0.0:
            break
        if s <= seg_len[j]:
            return ax + s * seg_ux[j], ay + s * seg_uy[j]
        if j == n_wp - 1:
            return waypoints[j, 0], waypoints[j, 1]
    return waypoints[k, 0], waypoints[k, 1]


@law_jit
def arc_curvature(x_g_mm: float, y_g_mm: float) -> float:
    """Curvature κ = 2·y_g / l² [1/mm] of the arc from the robot, tangent to its heading, through
    the goal point (x_g, y_g) in the robot frame, l² = x_g² + y_g² (Coulter 1992, §2)."""
    return 2.0 * y_g_mm / (x_g_mm * x_g_mm + y_g_mm * y_g_mm)
