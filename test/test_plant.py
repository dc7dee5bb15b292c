"""The plant object: rest, accuracy against a tight Radau solution, cavitation, faults and counters."""

import numpy as np
import pytest

from road_generator import event_road, paper_road
from support import preset_config
from suspension_plant import model as m
from suspension_plant import parameters
from suspension_plant import parameters as P
from suspension_plant.equilibrium import static_state
from suspension_plant.model import outputs
from suspension_plant.plant import Plant, PlantFault
from suspension_plant.reference import reference_run


def make_plant(config, p, x0, f0, road0=np.zeros(4), batch=1):
    return Plant(p, np.tile(x0, (batch, 1)), f0, np.tile(road0, (batch, 1)), 1.0 / config.shared["control_rate_hz"],
                 config.nodes["plant"]["substeps"])


def test_passive_plant_at_rest_stays_put_for_10_s(preset):
    name, config, p, x0, f0 = preset
    plant = make_plant(config, p, x0, f0)
    zero = np.zeros((1, 4))
    for _ in range(10000):
        y = plant.step(zero, zero)
    moved = np.abs(plant.state[0, :m.WHEEL_V] - x0[:m.WHEEL_V])
    assert moved[[m.HEAVE, m.ROLL, m.PITCH]].max() < 1e-6
    assert moved[m.WHEEL_Z:].max() < 1e-6
    assert abs(y[0, m.Y_HEAVE_ACC]) < 1e-6


def test_fixed_step_matches_tight_radau_on_a_rough_road(preset):
    """0.25 s of P = 1 on k_road = 5e-5 m (0.49 mm RMS, the road the substeps were chosen on: the
    paper preset's gain) with a valve command sequence that moves every strut; body vertical
    acceleration within 1e-3 relative RMS of Radau at rtol 1e-9. Measured 2.6e-4 (paper) and
    2.4e-4 (realistic), 2.9e-4 and 3.0e-4 over 0.5 s: a longer run finds no larger error and costs
    the fast tests a Radau integration per tick. On the realistic preset's own 5e-4 m it is 2.4e-3
    (2026-12-24), inside the 1e-2 its gain was chosen on (bench/road_gain_accuracy.py)."""
    name, config, p, x0, f0 = preset
    dt = 1.0 / config.shared["control_rate_hz"]
    rg = config.nodes["road_generator"]
    road = paper_road(1.0, 0.25, dt, gain=5.0e-5, cutoff_hz=rg["cutoff_hz"], seed=7)
    x0, f0 = _on_road(p, road[0])
    t = np.arange(road.shape[0] - 1) * dt
    commands = 0.05 * p[P.MAX_FLOW] * np.sin(2 * np.pi * np.outer(t, [3.0, 4.0, 5.0, 6.0]))
    _, ref = reference_run(p, x0, f0, road, commands, dt)
    plant = make_plant(config, p, x0, f0, road[0])
    acc = np.array([plant.step(commands[k:k + 1], road[k + 1:k + 2])[0, m.Y_HEAVE_ACC]
                    for k in range(commands.shape[0])])
    expected = ref[1:, m.Y_HEAVE_ACC]
    error = np.sqrt(np.mean((acc - expected) ** 2) / np.mean(expected ** 2))
    assert error < 1e-3, f"{name}: relative RMS error {error:.2e}"


def _on_road(p, road0):
    return static_state(p, road=road0)


def test_fixed_step_matches_tight_radau_through_cavitation():
    """The paper preset's passive car over its bump event (the preset's height, length and speed,
    the front wheels there at 0.05 s): each strut's oil column separates as its wheel runs off
    the crest and closes again on a pressure spike of 20 MPa. Body vertical acceleration within
    1e-3 relative RMS of Radau at rtol 1e-9, and the plant's cavitation time that of Radau's
    pressures sitting on the cavitation pressure, within two ticks."""
    config = preset_config("paper")
    p = parameters.pack(config.shared)
    dt = 1.0 / config.shared["control_rate_hz"]
    rg = config.nodes["road_generator"]
    road = event_road("bump", rg["event_height"], rg["speed"], 0.3, dt, config.shared["vehicle.corner_x"],
                      event_start=0.05, length=rg["event_length"])
    x0, f0 = _on_road(p, road[0])
    closed = np.zeros((road.shape[0] - 1, 4))
    _, ref = reference_run(p, x0, f0, road, closed, dt)
    plant = make_plant(config, p, x0, f0, road[0])
    acc = np.array([plant.step(closed[k:k + 1], road[k + 1:k + 2])[0, m.Y_HEAVE_ACC] for k in range(closed.shape[0])])
    expected = ref[1:, m.Y_HEAVE_ACC]
    error = np.sqrt(np.mean((acc - expected) ** 2) / np.mean(expected ** 2))
    assert error < 1e-3, f"relative RMS error {error:.2e}"
    held = np.sum(ref[1:, m.Y_CYL_P:m.Y_CYL_P + 4] == p[P.CAVITATION_PRESSURE], axis=0) * dt
    assert np.all(held > 0.004), held
    assert np.abs(plant.cavitation_time[0] - held).max() <= 2 * dt, (plant.cavitation_time[0], held)


def test_a_drained_cylinder_cavitates_and_its_column_closes_on_the_oil_left(preset):
    """The valve drains corner 3 (rl) at full flow for 10 ms, then closes. Its oil column
    separates at once: the pressure is held at the cavitation pressure while the cavity is open,
    that time is counted at that corner alone, and the run goes on until the body has settled on
    the column, closed again."""
    name, config, p, x0, f0 = preset
    plant = make_plant(config, p, x0, f0)
    drain = np.array([[0.0, 0.0, -p[P.MAX_FLOW], 0.0]])
    pressure, cavity = [], []
    for k in range(1500):
        y = plant.step(drain if k < 10 else np.zeros((1, 4)), np.zeros((1, 4)))
        pressure.append(y[0, m.Y_CYL_P + 2])
        cavity.append(plant.state[0, m.CAVITY + 2])
    pressure, cavity = np.array(pressure), np.array(cavity)
    assert cavity[0] > 0.0 and cavity[-1] == 0.0
    assert np.all(pressure[cavity > 0.0] == p[P.CAVITATION_PRESSURE])
    assert pressure[-1] > 1e6  # carrying its share of the body again
    # the plant counts at substeps, the ticks sample: each time the column opens, they may differ by a tick
    openings = 1 + np.count_nonzero(np.diff((cavity > 0.0).astype(int)) == 1)
    assert plant.cavitation_time[0, 2] == pytest.approx(np.count_nonzero(cavity) * 1e-3, abs=openings * 1e-3)
    assert plant.cavitation_time[0, [0, 1, 3]].tolist() == [0.0, 0.0, 0.0]
    assert np.all(np.isfinite(plant.state))


def test_no_oil_is_made_or_lost_through_the_cavity():
    """Paper preset (its orifice passes next to nothing): drain 10 ms from corner 3 at full flow,
    let the column open, close and the body settle. Eq. 8 keeps the oil volume at the cavitation
    pressure, W = V e^((p_c - p_v) / beta), changing by the flow let in alone, and so does the
    cavity (W = V - V_cav while open): W ends short of its start by the volume the valve passed."""
    config = preset_config("paper")
    p = parameters.pack(config.shared)
    x0, f0 = static_state(p)
    plant = make_plant(config, p, x0, f0)
    drain = np.array([[0.0, 0.0, -p[P.MAX_FLOW], 0.0]])
    drained = 0.0
    for k in range(1500):
        y = plant.step(drain if k < 10 else np.zeros((1, 4)), np.zeros((1, 4)))
        drained -= y[0, m.Y_VALVE_FLOW + 2] * 1e-3
    assert plant.state[0, m.CAVITY + 2] == 0.0 and plant.cavitation_time[0, 2] > 0.05

    def oil(stroke, p_c):
        volume = p[P.DEAD_VOLUME] + p[P.PISTON_AREA] * stroke
        return volume * np.exp((p_c - p[P.CAVITATION_PRESSURE]) / p[P.BULK_MODULUS])

    zero = np.zeros(4)
    start = oil(outputs(x0, zero, zero, zero, p, f0)[m.Y_STROKE + 2], x0[m.CYL_P + 2])
    end = oil(y[0, m.Y_STROKE + 2], y[0, m.Y_CYL_P + 2])
    assert drained == pytest.approx(10 * 1e-3 * 0.998 * p[P.MAX_FLOW])  # the dead zone's offset
    assert start - end == pytest.approx(drained, rel=2e-3)


def test_non_finite_state_names_the_variable(preset):
    name, config, p, x0, f0 = preset
    x = x0.copy()
    x[m.WHEEL_V + 1] = np.nan
    with pytest.raises(PlantFault, match=r"initial corner 2: state wheel_v is not finite at t = 0\.0000 s"):
        make_plant(config, p, x, f0)
    x = x0.copy()
    x[m.HYST + 3] = 1e308  # finite, but the next evaluation overflows
    plant = make_plant(config, p, x, f0)
    with pytest.raises(PlantFault, match=r"corner \d: state \w+ is not finite at t = 0\.0010 s"):
        plant.step(np.zeros((1, 4)), np.zeros((1, 4)))


def test_lift_off_bump_stop_and_saturation_are_counted():
    """Realistic preset: the road under wheel 1 falls away at once to 1 cm below its unloaded
    tyre; the wheel drops, off
    the road, until it lands, its strut extending onto the rebound stop (set 3 mm beyond the
    static stroke); a command above u_max saturates. Each is counted per corner and the run goes
    on. (The paper preset's locked oil column lets a wheel drop only by cavitating, tested above.)"""
    config = preset_config("realistic")
    p = parameters.pack(config.shared)
    x0, f0 = static_state(p)
    static_stroke = outputs(x0, np.zeros(4), np.zeros(4), np.zeros(4), p, f0)[m.Y_STROKE]
    p[P.STROKE_MAX] = static_stroke + 0.003
    p[P.MAX_FLOW] = 1e-8  # a tiny valve, so that saturating it does not upset the car
    plant = make_plant(config, p, x0, f0)
    road = np.array([[x0[m.WHEEL_Z] - 0.01, 0.0, 0.0, 0.0]])  # 1 cm below the unloaded tyre
    plant.road[:] = road
    command = np.array([[0.0, 0.0, 0.0, 2.0 * p[P.MAX_FLOW]]])
    for k in range(300):
        plant.step(command if k < 5 else np.zeros((1, 4)), road)
    fall = np.sqrt(2 * 0.01 / (p[P.GRAVITY] + f0[0] / p[P.WHEEL_MASS]))  # free fall under its load
    assert plant.liftoff_time[0, 0] == pytest.approx(fall, rel=0.5)
    assert plant.liftoff_time[0, 1:].tolist() == [0.0, 0.0, 0.0]
    assert plant.bump_stop_time[0, 0] > 0.0
    assert plant.saturated_ticks[0].tolist() == [0, 0, 0, 5]


def test_a_batch_runs_each_scenario_as_alone(preset):
    name, config, p, x0, f0 = preset
    dt = 1.0 / config.shared["control_rate_hz"]
    roads = np.stack([paper_road(0.1, 0.2, dt, gain=config.nodes["road_generator"]["gain"], seed=s)
                      for s in (1, 2, 3)])
    batch = make_plant(config, p, x0, f0, roads[:, 0][0], batch=3)
    batch.road[:] = roads[:, 0]
    zero = np.zeros((3, 4))
    alone = [make_plant(config, p, x0, f0, roads[b, 0]) for b in range(3)]
    for k in range(roads.shape[1] - 1):
        yb = batch.step(zero, roads[:, k + 1])
        for b in range(3):
            assert np.array_equal(alone[b].step(zero[:1], roads[b, k + 1:k + 2])[0], yb[b])
