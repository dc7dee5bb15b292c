"""The four corners, named once.

Table 1 order: 1 = front right (x 1.0, y -0.6), 2 = front left (1.0, 0.8),
3 = rear left (-1.4, 0.8), 4 = rear right (-1.4, -0.6). Arrays with a corner axis use
this order; ROS namespaces and topic names use these names.
"""

CORNERS = ("fr", "fl", "rl", "rr")
N_CORNERS = len(CORNERS)
