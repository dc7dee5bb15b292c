"""Power balance of the struts along a recorded trajectory (docs/model.md, "Power balance").

An independent account, not the model's: Δz (eq. 5) and l3 (eq. 4) are recomputed here in numpy
from the recorded states, their rates by central differences in time, q_a from the orifice law
(eq. 9) on the recorded pressures. Per corner, at the interior samples t_1 .. t_{n-1}:

    valve        p_c u                       what `mean_hydraulic_power_W` averages
    piston       p_c A_c l3'                 the oil's power on the piston
    compression  p_c (V0 + A_c s_c) p_c'/β   the oil's compression (eq. 8)
    accumulator  −p_c q_a                    power the cylinder returns to the orifice/accumulator
    linkage      F^_s Δz' + η l3'²           the ideal strut force's power on body and wheel, plus
                                             the piston friction's loss

The cylinder's continuity (eq. 8) gives valve = piston + compression + accumulator whatever the
transmission ratio; piston = linkage holds iff F^_s = F_c dl3/dΔz, the `virtual_work` ratio.
Valid while no column is cavitating and no bump stop is touched (those forces are not counted).
"""

import numpy as np

from . import model as m
from . import parameters as P


def strut_lengths(states, p):
    """(Δz, l3) [m], each (n, 4), of states (n, N_STATE), by eq. 5 and eq. 4 in numpy."""
    x, y = p[P.CORNER_X:P.CORNER_X + 4], p[P.CORNER_Y:P.CORNER_Y + 4]
    mount = (states[:, m.HEAVE, None] + x * np.sin(states[:, m.PITCH, None])
             + y * np.sin(states[:, m.ROLL, None]))
    dz = mount - states[:, m.WHEEL_Z:m.WHEEL_Z + 4]
    l1, l2 = p[P.L1], p[P.L2]
    l3 = np.sqrt(l1 ** 2 + l2 ** 2 + 2.0 * l1 * dz / np.sqrt(1.0 + (dz / l2) ** 2))
    return dz, l3


def power_terms(states, outputs, valve_flow, p, dt):
    """The power terms above [W], each (n - 1, 4), at samples 1 .. n-1 of a recorded run.

    states (n + 1, N_STATE) and outputs (n + 1, N_OUT) at t_k = k dt, k = 0..n; valve_flow
    (n, 4) the flow u_k held over [t_k, t_k+1] (the centred difference at t_k spans u_{k-1}
    and u_k, so u is their mean there).
    """
    dz, l3 = strut_lengths(states, p)
    rate = lambda v: (v[2:] - v[:-2]) / (2.0 * dt)  # noqa: E731
    dz_rate, l3_rate = rate(dz), rate(l3)
    p_c = states[1:-1, m.CYL_P:m.CYL_P + 4]
    p_a = states[1:-1, m.ACC_P:m.ACC_P + 4]
    area = p[P.PISTON_AREA]
    u = 0.5 * (valve_flow[:-1] + valve_flow[1:])
    dp = p_a - p_c
    q_a = (p[P.DISCHARGE] * p[P.ORIFICE_AREA] * np.sqrt(2.0 / p[P.DENSITY]) * dp
           / (dp ** 2 + p[P.TRANSITION_PRESSURE] ** 2) ** 0.25)
    stroke = l3[1:-1] - np.hypot(p[P.L1], p[P.L2])
    volume = p[P.DEAD_VOLUME] + area * stroke
    ideal = outputs[1:-1, m.Y_IDEAL_FORCE:m.Y_IDEAL_FORCE + 4]
    return {
        "valve": p_c * u,
        "piston": p_c * area * l3_rate,
        "compression": p_c * volume * rate(states[:, m.CYL_P:m.CYL_P + 4]) / p[P.BULK_MODULUS],
        "accumulator": -p_c * q_a,
        "linkage": ideal * dz_rate + p[P.VISCOUS_FRICTION] * l3_rate ** 2,
    }


def recorded_run(plant, commands, road):
    """(states (n+1, N_STATE), outputs (n+1, N_OUT)) of scenario 0 of `plant` stepped with valve
    commands (n, 4) [m^3/s] over road (n+1, 4) [m], from its current state: what `power_terms`
    reads. Refused if a counter moved (lift-off, bump stop, saturation, cavitation), where the
    account does not hold."""
    states, outputs = [plant.state[0].copy()], [plant.outputs[0].copy()]
    for k in range(commands.shape[0]):
        outputs.append(plant.step(commands[k:k + 1], road[k + 1:k + 2])[0].copy())
        states.append(plant.state[0].copy())
    if plant.counters[0].any():
        raise ValueError(f"the run left the range of the power account: counters {plant.counters[0].tolist()}")
    return np.array(states), np.array(outputs)
