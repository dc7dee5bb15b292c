"""Non-ideal actuator: Bouc-Wen hysteresis on the strut force (eq. 15), dead zone and saturation
on the valve command, and the bump stops at the ends of the stroke."""

from .jit import njit


@njit(cache=True)
def valve_flow(command, max_flow, dead_zone_left, dead_zone_right, slope):
    """Applied control flow u [m^3/s] for a commanded flow [m^3/s].

    Dead zone (spool overlap) between dead_zone_left * u_max and dead_zone_right * u_max,
    slope m_dz outside it, then saturation at |u| <= u_max. Returns (u, saturated).
    """
    left = dead_zone_left * max_flow
    right = dead_zone_right * max_flow
    if command > right:
        u = slope * (command - right)
    elif command < left:
        u = slope * (command - left)
    else:
        u = 0.0
    if u > max_flow:
        return max_flow, True
    if u < -max_flow:
        return -max_flow, True
    return u, False


@njit(cache=True)
def hysteresis_rate(h, ideal_force_rate, gamma, alpha, exponent):
    """Bouc-Wen state rate dh/dt [N/s] (eq. 15), driven by the ideal force rate [N/s]."""
    ah = abs(h)
    if exponent == 1.0:  # the common case, without the cost of two powers
        return ideal_force_rate - gamma * abs(ideal_force_rate) * h - alpha * ideal_force_rate * ah
    return (ideal_force_rate
            - gamma * abs(ideal_force_rate) * ah ** (exponent - 1.0) * h
            - alpha * ideal_force_rate * ah ** exponent)


@njit(cache=True)
def hysteresis_stiffness(ideal_force_rate, gamma, alpha, exponent):
    """Bound on |d(dh/dt)/dh| [1/s] of `hysteresis_rate` over |h| <= h_max = (1/(gamma+alpha))^(1/n):
    n (gamma + alpha)^(1/n) |dF^_s/dt|. (A bound, not the local value: that one vanishes where h
    moves away from its bound, and a step that turns h round would then go unseen.)"""
    return exponent * (gamma + alpha) ** (1.0 / exponent) * abs(ideal_force_rate)


@njit(cache=True)
def real_strut_force(ideal_force, ideal_force_static, h, mu1, mu2):
    """Strut force with hysteresis F_s [N]: acts on the deviation from the initial equilibrium."""
    return ideal_force_static + mu1 * (ideal_force - ideal_force_static) + mu2 * h


@njit(cache=True)
def bump_stop_force(stroke, stroke_rate, stroke_max, stiffness, damping):
    """End-stop force along the cylinder [N], positive extending; 0 inside |s_c| < s_c,max.

    A stiff damped contact that can only push the piston back into its range.
    """
    if stroke > stroke_max:
        return min(0.0, -stiffness * (stroke - stroke_max) - damping * stroke_rate)
    if stroke < -stroke_max:
        return max(0.0, stiffness * (-stroke_max - stroke) - damping * stroke_rate)
    return 0.0
