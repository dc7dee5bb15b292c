"""A tight-tolerance reference integration of the same equations with scipy's Radau.

Used to verify the fixed-step integrator of `plant.py` (tests and bench/integrator_choice.py):
valve flow held per control period, road linear between ticks, exactly as `Plant.step`, the
pressure / cavity pair of each cylinder written back on its branches at each tick.
"""

import numpy as np
from scipy.integrate import solve_ivp

from . import model as m
from . import parameters as P
from .actuator import valve_flow


#: absolute tolerances per state: positions, rates, pressures, hysteresis
def state_atol(scale=1.0):
    """Per-state absolute tolerance (N_STATE,) for the reference integration."""
    atol = np.empty(m.N_STATE)
    atol[[m.HEAVE, m.ROLL, m.PITCH]] = 1e-10
    atol[[m.HEAVE_RATE, m.ROLL_RATE, m.PITCH_RATE]] = 1e-9
    atol[m.WHEEL_Z:m.WHEEL_Z + 4] = 1e-10
    atol[m.WHEEL_V:m.WHEEL_V + 4] = 1e-9
    atol[m.CYL_P:m.CYL_P + 4] = 1e-3
    atol[m.ACC_P:m.ACC_P + 4] = 1e-3
    atol[m.HYST:m.HYST + 4] = 1e-6
    # about the pressure tolerance's worth of oil volume, beta V_cav / V ~ 1e-3 Pa
    atol[m.CAVITY:m.CAVITY + 4] = 1e-16
    return atol * scale


def held_inputs(p, command, road0, road1, period):
    """(valve flows (4,), road rate (4,)) over one control period, as `Plant.step` holds them: the
    commanded flows through the valve's dead zone and saturation, the road linear between ticks."""
    u = np.array([valve_flow(c, p[P.MAX_FLOW], p[P.DZ_LEFT], p[P.DZ_RIGHT], p[P.DZ_SLOPE])[0] for c in command])
    return u, (road1 - road0) / period


def reference_run(p, x0, static_force, road, commands, period, rtol=1e-9):
    """Integrate tick by tick with Radau; returns (states (n+1, N_STATE), outputs (n+1, N_OUT)).

    road (n+1, 4) heights at the ticks; commands (n, 4) commanded valve flows per tick.
    """
    n = commands.shape[0]
    states = np.empty((n + 1, m.N_STATE))
    outs = np.empty((n + 1, m.N_OUT))
    states[0] = x0
    outs[0] = m.outputs(x0, np.zeros(4), road[0], np.zeros(4), p, static_force)
    atol = state_atol()
    dx = np.empty(m.N_STATE)
    y = np.empty(m.N_OUT)
    w = np.empty((m.N_WORK, 4))
    x = np.array(x0, dtype=float)
    for k in range(n):
        u, rate = held_inputs(p, commands[k], road[k], road[k + 1], period)

        def f(t, s):
            m.derivatives(s, u, road[k] + rate * t, rate, p, static_force, dx, y, w)
            return dx.copy()

        sol = solve_ivp(f, (0.0, period), x, method="Radau", rtol=rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(f"reference integration failed at tick {k}: {sol.message}")
        x = sol.y[:, -1].copy()
        m.settle_cavities(x, p)
        states[k + 1] = x
        outs[k + 1] = m.outputs(x, u, road[k + 1], rate, p, static_force)
    return states, outs
