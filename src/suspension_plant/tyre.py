"""Tyre with a flat contact patch and adiabatic air (docs/model.md eq. 11 to 14), lift-off included."""

import math

from .jit import njit


@njit(cache=True)
def tyre_static_force(deflection, width, radius, pressure, volume):
    """Contact force L W p_t [N] at deflection Δr = z_r - z_us [m]; 0 off the road."""
    if deflection <= 0.0:
        return 0.0
    d = min(deflection, radius)
    length = 2.0 * math.sqrt(2.0 * radius * d - d * d)
    displaced = width * (radius * radius * math.acos((radius - d) / radius) - length * (radius - d) / 2.0)
    return length * width * pressure * volume / (volume - displaced)


@njit(cache=True)
def tyre_stiffness(deflection, width, radius, pressure, volume):
    """d(L W p_t)/dΔr [N/m] at deflection Δr [m] (0 off the road): with S = sqrt(2 r_n Δr - Δr^2),
    L = 2 S and dΔV/dΔr = W L (the patch area), so
    dF/dΔr = W p_n V_n (dL/dΔr / (V_n - ΔV) + W L^2 / (V_n - ΔV)^2), dL/dΔr = 2 (r_n - Δr) / S."""
    if deflection <= 0.0 or deflection >= radius:
        return 0.0
    root = math.sqrt(2.0 * radius * deflection - deflection * deflection)
    length = 2.0 * root
    free = volume - width * (radius * radius * math.acos((radius - deflection) / radius)
                             - length * (radius - deflection) / 2.0)
    return width * pressure * volume * (2.0 * (radius - deflection) / root / free + width * length * length / free ** 2)


@njit(cache=True)
def tyre_force(deflection, deflection_rate, width, radius, pressure, volume, damping):
    """Tyre force F_t [N] (eq. 11): a tyre only pushes, and not at all while off the road."""
    if deflection <= 0.0:
        return 0.0
    return max(0.0, tyre_static_force(deflection, width, radius, pressure, volume) + damping * deflection_rate)
