"""The struts' power balance (docs/model.md, "Power balance"): with the virtual-work ratio the
piston's power reaches body and wheel, and the hydraulic power metric is what the struts deliver;
with eq. 3's G neither holds away from Δz = 0. Powers recomputed from the recorded states by
finite differences (`suspension_plant.energy`), not from the model's derivatives."""

import numpy as np
import pytest

from metrics.comfort import Trace, compute_metrics
from road_generator import paper_road
from support import preset_config
from suspension_plant import model as m
from suspension_plant import parameters as P
from suspension_plant.energy import power_terms, recorded_run
from suspension_plant.equilibrium import static_state
from suspension_plant.plant import Plant

DURATION = 0.5  # [s]


def _run(name, transmission):
    """0.5 s of P = 1 on k_road = 5e-5 m (0.49 mm RMS, the paper preset's gain; on the realistic
    preset's own 5e-4 m a rear tyre leaves the road, outside the power account) with a command
    sequence that moves every strut: (p, dt, states, outputs)."""
    config = preset_config(name, sets=[f"strut.transmission={transmission}"])
    p = P.pack(config.shared)
    dt = 1.0 / config.shared["control_rate_hz"]
    rg = config.nodes["road_generator"]
    road = paper_road(1.0, DURATION, dt, gain=5.0e-5, cutoff_hz=rg["cutoff_hz"], seed=7)
    t = np.arange(road.shape[0] - 1) * dt
    commands = 0.05 * p[P.MAX_FLOW] * np.sin(2 * np.pi * np.outer(t, [3.0, 4.0, 5.0, 6.0]))
    x0, f0 = static_state(p, road=road[0])
    plant = Plant(p, x0, f0, road[:1], dt, config.nodes["plant"]["substeps"])
    states, outputs = recorded_run(plant, commands, road)
    return p, dt, states, outputs


def _relative(a, b):
    return float(np.sqrt(np.mean(a ** 2) / np.mean(b ** 2)))


def _metric_power(outputs, dt):
    """`mean_hydraulic_power_W` as the metrics compute it, over the whole run."""
    y = outputs[1:]
    corners = lambda col: y[:, col:col + 4]  # noqa: E731
    trace = Trace(dt, y[:, m.Y_HEAVE_ACC], y[:, m.Y_ROLL_ACC], y[:, m.Y_PITCH_ACC], corners(m.Y_STROKE),
                  corners(m.Y_TYRE_FORCE), corners(m.Y_CYL_P), corners(m.Y_VALVE_FLOW))
    return compute_metrics(trace, trace, 1.0, np.zeros(4), warmup=0.0)["metrics"]["mean_hydraulic_power_W"]


@pytest.mark.parametrize("name", ["paper", "realistic"])
@pytest.mark.parametrize("transmission", ["paper", "virtual_work"])
def test_piston_power_reaches_the_linkage_only_with_the_virtual_work_ratio(name, transmission):
    p, dt, states, outputs = _run(name, transmission)
    terms = power_terms(states, outputs, outputs[1:, m.Y_VALVE_FLOW:m.Y_VALVE_FLOW + 4], p, dt)
    # the cylinder's continuity holds for any ratio: what is left is the differences' error (the
    # realistic orifice's 0.5 ms time constant against the 1 ms samples); measured 4e-5 and 2e-2
    cylinder = terms["valve"] - terms["piston"] - terms["compression"] - terms["accumulator"]
    assert _relative(cylinder, terms["valve"]) < 0.05
    # away from Δz = 0 the strokes move: the run is not at the design point, where both ratios agree
    dz_static = states[0, m.HEAVE] - states[0, m.WHEEL_Z:m.WHEEL_Z + 4]
    assert np.abs(dz_static).min() > 0.005  # 10 to 32 mm
    linkage = _relative(terms["piston"] - terms["linkage"], terms["piston"])
    mechanical = np.mean(np.sum(terms["linkage"] + terms["compression"] + terms["accumulator"], axis=1))
    hydraulic = _metric_power(outputs, dt)
    if transmission == "virtual_work":
        assert linkage < 1e-4            # measured 2e-5 (paper), 8e-6 (realistic)
        # measured +0.2 % both (the metric holds p_c at the end of each held period)
        assert mechanical == pytest.approx(hydraulic, rel=0.01)
    else:
        assert linkage > 0.1             # measured 0.17 and 0.16
        assert mechanical - hydraulic > 0.1 * hydraulic  # measured +17 % and +21 %
