"""Strut geometry (docs/model.md eq. 3, 4, 5, 7): mount heights, cylinder length, stroke, ratio G."""

import math

from .jit import njit


@njit(cache=True)
def mount_height(heave, roll, pitch, x, y):
    """Body mount height z_i = z_s + x_i sin(phi) + y_i sin(theta) [m] (eq. 5)."""
    return heave + x * math.sin(pitch) + y * math.sin(roll)


@njit(cache=True)
def design_length(l1, l2):
    """Cylinder length at Δz = 0 [m]: sqrt(l1^2 + l2^2) (eq. 7)."""
    return math.sqrt(l1 * l1 + l2 * l2)


# A state running away can fold the linkage (l3 = 0 when l1 = l2): the quotients then turn
# infinite (numpy's error model) rather than raise, so that the plant reports the state.
@njit(cache=True, error_model="numpy")
def cylinder_kinematics(dz, l1, l2):
    """Cylinder length l3 and its first two derivatives with respect to Δz (eq. 4).

    Returns (l3 [m], dl3/dΔz [-], d2l3/dΔz2 [1/m]).
    """
    q = dz / l2
    w = 1.0 + q * q
    root = math.sqrt(w)
    l3 = math.sqrt(l1 * l1 + l2 * l2 + 2.0 * l1 * dz / root)
    dl3 = l1 / (l3 * w * root)
    d2l3 = -dl3 * dl3 / l3 - 3.0 * l1 * q / (l2 * l3 * w * w * root)
    return l3, dl3, d2l3


@njit(cache=True, error_model="numpy")
def transmission_ratio(l3, dl3, d2l3, l1, l2, virtual_work):
    """Force transmission ratio G and dG/dl3-type rate factor.

    Returns (G, dG_ddz): G maps the cylinder force to the strut force on the body; dG_ddz is
    dG/dΔz, so that dG/dt = dG_ddz * dΔz/dt. The paper's G (eq. 3) is the law-of-cosines ratio;
    `virtual_work` selects dl3/dΔz, the ratio for which hydraulic and mechanical power balance.
    """
    if virtual_work:
        return dl3, d2l3
    g = (l3 * l3 + l1 * l1 - l2 * l2) / (2.0 * l1 * l3)
    dg_dl3 = 1.0 / (2.0 * l1) - (l1 * l1 - l2 * l2) / (2.0 * l1 * l3 * l3)
    return g, dg_dl3 * dl3
