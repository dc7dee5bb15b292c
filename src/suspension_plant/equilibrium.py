"""Exact static equilibrium of the plant at a given body pose (no transient at start).

The four supports are statically indeterminate; the load split is the one the controller
allocation uses (docs/model.md eq. 2, 23): total weight, zero roll and pitch moment, and
y3 F3 + y4 F4 = 0.
"""

import numpy as np

from . import model as m
from . import parameters as P
from .geometry import cylinder_kinematics, design_length, mount_height, transmission_ratio
from .tyre import tyre_static_force, tyre_stiffness


def allocation_matrix(corner_x, corner_y):
    """The 4x4 matrix of eq. 2 and 23 mapping strut forces to (u_z, u_theta, u_phi, 0)."""
    x = np.asarray(corner_x, dtype=float)
    y = np.asarray(corner_y, dtype=float)
    return np.array([np.ones(4), y, x, [0.0, 0.0, y[2], y[3]]])


def static_loads(p):
    """Static strut forces on the body [N] (4,) that carry the body's weight."""
    a = allocation_matrix(p[P.CORNER_X:P.CORNER_X + 4], p[P.CORNER_Y:P.CORNER_Y + 4])
    return np.linalg.solve(a, [p[P.BODY_MASS] * p[P.GRAVITY], 0.0, 0.0, 0.0])


def tyre_deflection(p, load):
    """Static tyre deflection Δr [m] that carries `load` [N]."""
    def residual(d):
        return tyre_static_force(d, p[P.TYRE_WIDTH], p[P.TYRE_RADIUS], p[P.TYRE_PRESSURE],
                                 p[P.TYRE_VOLUME]) - load
    from scipy.optimize import brentq  # at use: a node that never solves starts faster
    return brentq(residual, 1e-12, p[P.TYRE_RADIUS], xtol=1e-15, rtol=1e-15, maxiter=200)


def tyre_rate(p, load):
    """Tyre stiffness dF_t/dΔr [N/m] at the static deflection that carries `load` [N]."""
    return tyre_stiffness(tyre_deflection(p, load), p[P.TYRE_WIDTH], p[P.TYRE_RADIUS], p[P.TYRE_PRESSURE],
                          p[P.TYRE_VOLUME])


def static_deflections(p, pose=(0.0, 0.0, 0.0), forces=None, road=None):
    """Strut deflections Δz = z_i - z_us,i [m] (4,) with the body at pose (heave, roll, pitch) and
    each wheel on its tyre, deflected under its strut force `forces` (4,) [N] (default the static
    load split) plus its own weight, on road heights `road` (4,) [m] (default flat at 0)."""
    forces = static_loads(p) if forces is None else np.asarray(forces, dtype=float)
    road = np.zeros(4) if road is None else np.asarray(road, dtype=float)
    dz = np.empty(4)
    for i in range(4):
        wheel = road[i] - tyre_deflection(p, forces[i] + p[P.WHEEL_MASS] * p[P.GRAVITY])
        dz[i] = mount_height(pose[0], pose[1], pose[2], p[P.CORNER_X + i], p[P.CORNER_Y + i]) - wheel
    return dz


def static_state(p, heave=0.0, roll=0.0, pitch=0.0, strut_forces=None, road=None):
    """Equilibrium state (N_STATE,) and the ideal strut forces (4,) with the wheels standing on
    road heights `road` (4,) [m] (default a flat road at z_r = 0).

    The body sits at the given pose (core signs); each strut carries `strut_forces` (default the
    static load split) from oil pressure alone, the accumulator matches the cylinder (no flow)
    and the hysteresis state is zero. Raises ValueError naming the corner whose static stroke
    lies beyond s_c,max.
    """
    forces = static_loads(p) if strut_forces is None else np.asarray(strut_forces, dtype=float)
    x = np.zeros(m.N_STATE)
    x[m.HEAVE], x[m.ROLL], x[m.PITCH] = heave, roll, pitch
    road = np.zeros(4) if road is None else np.asarray(road, dtype=float)
    l1, l2 = p[P.L1], p[P.L2]
    for i in range(4):
        wheel_load = forces[i] + p[P.WHEEL_MASS] * p[P.GRAVITY]
        if wheel_load <= 0.0:
            raise ValueError(f"corner {i + 1}: static wheel load {wheel_load:.1f} N is not positive")
        x[m.WHEEL_Z + i] = road[i] - tyre_deflection(p, wheel_load)
        dz = mount_height(heave, roll, pitch, p[P.CORNER_X + i], p[P.CORNER_Y + i]) - x[m.WHEEL_Z + i]
        l3, dl3, d2l3 = cylinder_kinematics(dz, l1, l2)
        stroke = l3 - design_length(l1, l2)
        if abs(stroke) >= p[P.STROKE_MAX]:
            raise ValueError(f"corner {i + 1}: static stroke {stroke:.4f} m is beyond s_c,max "
                             f"{p[P.STROKE_MAX]} m at this body pose")
        ratio, _ = transmission_ratio(l3, dl3, d2l3, l1, l2, p[P.VIRTUAL_WORK] > 0.5)
        x[m.CYL_P + i] = x[m.ACC_P + i] = forces[i] / (ratio * p[P.PISTON_AREA])
    return x, forces
