"""The evidence for the integrator: fixed-step RK4 at several substep counts against scipy's
Radau (rtol 1e-9, per-state atol) on 2 s of the paper road at P = 1 on k_road = 5e-5 m, the road
the substeps were chosen on (bench/road_gain_accuracy.py checks them on each preset's gain), with a valve
command sequence, for both presets; and the stiffest linearised mode, which bounds the step.

Prints, per preset and substep count, the relative RMS error of the body vertical acceleration
and the cost per control tick. Then the alternative a stiff mode suggests: a linearly implicit
step, here the L-stable third-order Rosenbrock-W method ROS34PW2 (Rang & Angermann, BIT 45 (2005)
761-787) with the exact (finite-difference) Jacobian of the whole state at each step, at one and
two steps a tick. It is written in numpy for its error only, so its cost is not printed.
"""

import time

import numpy as np
from scipy.linalg import lu_factor, lu_solve

from _common import ACCOUNT_GAIN, preset, relative_rms_error, rk4_heave_acc, rough_road, valve_commands
from suspension_plant import model as m
from suspension_plant.equilibrium import static_state
from suspension_plant.linearise import jacobian, spectral_radius
from suspension_plant.reference import held_inputs, reference_run

DURATION = 2.0

# ROS34PW2: (I - h GAMMA J) k_i = h f(t + c_i h, x + sum_j A_ij k_j) + h J sum_j G_ij k_j + g_i h^2 df/dt
GAMMA = 0.435866521508459
A = np.array([[0.0, 0.0, 0.0, 0.0],
              [0.871733043016918, 0.0, 0.0, 0.0],
              [0.844570600153694, -0.112990642364842, 0.0, 0.0],
              [0.0, 0.0, 1.0, 0.0]])
G = np.array([[0.0, 0.0, 0.0, 0.0],
              [-0.871733043016918, 0.0, 0.0, 0.0],
              [-0.903380570130441, 0.0541806723880953, 0.0, 0.0],
              [0.242123807060953, -1.22325058390451, 0.545260255335102, 0.0]])
B = np.array([0.242123807060953, -1.22325058390451, 1.54526025533510, 0.435866521508459])


def rosenbrock_heave_acc(p, x0, static_force, road, commands, period, steps):
    """Body heave accelerations (n,) of ROS34PW2 at `steps` steps a tick, inputs held as `Plant.step` holds them."""
    x = np.array(x0, dtype=float)
    h = period / steps
    acc = np.empty(commands.shape[0])
    for k, command in enumerate(commands):
        u, rate = held_inputs(p, command, road[k], road[k + 1], period)

        def f(state, t):
            return m.rhs(state, u, road[k] + rate * t, rate, p, static_force)

        for j in range(steps):
            t = j * h
            f0 = f(x, t)
            # forward differences in every state, cavities too, at the tick's road rate: not
            # linearise.jacobian, which holds the cavities and the road still, as at rest
            jac = np.empty((m.N_STATE, m.N_STATE))
            for q in range(m.N_STATE):
                e = 1e-7 * max(abs(x[q]), 1e-3)
                shifted = x.copy()
                shifted[q] += e
                jac[:, q] = (f(shifted, t) - f0) / e
            dfdt = (f(x, t + 1e-7) - f0) / 1e-7
            lu = lu_factor(np.eye(m.N_STATE) - h * GAMMA * jac)
            stages = np.zeros((4, m.N_STATE))
            for i in range(4):
                fi = f0 if i == 0 else f(x + A[i] @ stages, t + A[i].sum() * h)
                stages[i] = lu_solve(lu, h * fi + h * jac @ (G[i] @ stages) + (G[i].sum() + GAMMA) * h * h * dfdt)
            x = x + B @ stages
            m.settle_cavities(x, p)
        acc[k] = m.outputs(x, u, road[k + 1], rate, p, static_force)[m.Y_HEAVE_ACC]
    return acc


def main():
    for name in ("paper", "realistic"):
        config, p, dt = preset(name)
        road = rough_road(config, DURATION, gain=ACCOUNT_GAIN)
        n = road.shape[0] - 1
        commands = valve_commands(p, n, dt)
        x0, f0 = static_state(p, road=road[0])
        start = time.perf_counter()
        _, ref = reference_run(p, x0, f0, road, commands, dt)
        radau = (time.perf_counter() - start) / n
        expected = ref[1:, m.Y_HEAVE_ACC]
        stiff = spectral_radius(jacobian(p, x0, f0))
        print(f"{name}: stiffest linearised mode |lambda| = {stiff:.0f} 1/s (RK4 is stable for h |lambda| < 2.78: "
              f"h < {2.78 / stiff * 1e3:.3f} ms); Radau {1e6 * radau:.0f} us per tick; "
              f"configured substeps {config.nodes['plant']['substeps']}")
        for substeps in (1, 2, 3, 4, 6, 8):
            try:
                start = time.perf_counter()
                acc, _ = rk4_heave_acc(p, x0, f0, road, commands, dt, substeps)
                cost = (time.perf_counter() - start) / n
                error = relative_rms_error(acc, expected)
                print(f"  RK4 x{substeps}: relative RMS error {error:.2e}, {1e6 * cost:.1f} us per tick")
            except Exception as exc:  # an unstable step shows as an impossible state
                print(f"  RK4 x{substeps}: fails: {exc}")
        for steps in (1, 2):
            acc = rosenbrock_heave_acc(p, x0, f0, road, commands, dt, steps)
            print(f"  ROS34PW2 x{steps} (exact Jacobian, {4 * steps} evaluations a tick and {31 * steps} for it): "
                  f"relative RMS error {relative_rms_error(acc, expected):.2e}")


if __name__ == "__main__":
    main()
