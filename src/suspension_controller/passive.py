"""Passive comparison system: the same plant with the valve closed, u = 0 (the paper's u_i = 0).

No body level (the registry spec has body_law None): the simulator gives this law None for the
requested force and its rate. At rest any body pose is an equilibrium of the controller (it
does nothing), so `rest_force` returns None.
"""

import numpy as np

from .signals import ALL_CORNERS


class PassiveStrutLaw:
    """Valve closed: command 0 at every corner."""

    SETTINGS = ()

    def __init__(self, model, settings, period, corners=ALL_CORNERS):
        self.period = float(period)
        self.corners = tuple(int(c) for c in corners)
        self.settings = {}

    def reset(self, strut, requested_force=None, requested_force_rate=None):
        """Nothing to initialise."""

    def step(self, strut, requested_force=None, requested_force_rate=None):
        """Valve flow command (B, C) [m^3/s]: zeros."""
        return np.zeros(np.shape(strut.stroke))

    def rest_force(self, requested_force, stroke):
        """None: the controller imposes no rest force (any pose the plant rests at is kept)."""
        return None
