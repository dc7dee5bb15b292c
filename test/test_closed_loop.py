"""Closed-loop runs of the batch simulator: the paper's law against passive, the stroke barrier,
the closed-loop equilibrium, the heave reference."""

import math

import numpy as np
import pytest

from road_generator import event_road, ramp_road
from support import preset_config
from suspension_config.scenario import DEFAULTS, scenario_road
from suspension_controller.actuator_model import dz_from_stroke
from suspension_controller.closed_loop import closed_loop_equilibrium
from suspension_plant import model as m
from suspension_plant import parameters
from suspension_plant.geometry import cylinder_kinematics
from suspension_sil.simulate import evaluate, run


def test_sliding_beats_passive_on_the_default_scenario():
    config = preset_config(DEFAULTS["preset"], sets=[f"road_generator.power={DEFAULTS['power']}",
                                                     f"road_generator.seed={DEFAULTS['seed']}"])
    road = scenario_road(config, DEFAULTS["duration"])[None]
    active = run(config, "sliding", road)
    passive = run(config, "passive", road, start=active.start)
    result = evaluate(config, active, passive)
    assert result["Jc"] < 0.9 and result["Ja"] < 0.9
    assert result["metrics"]["passive_rms_body_acc_m_s2"] > result["metrics"]["rms_body_acc_m_s2"]


def test_stroke_barrier_keeps_the_stroke_inside_where_the_law_without_it_hits_its_stop():
    """An 18 cm, 4 m long bump at 5 m/s: the sliding law holding the body drives every strut of
    the realistic preset into its bump stop without the barrier (a = 0: 1.08 to 1.11 s_c,max, about
    0.18 s on each stop); its barrier (a = 90 N) keeps every stroke inside s_c,max (0.99). (The
    passive car of the virtual-work linkage strokes less, 0.58 s_c,max at corner 1.)"""
    config = preset_config("realistic")
    smax = config.shared["strut.stroke_max"]
    road = event_road("bump", 0.18, 5.0, 3.0, 1.0 / config.shared["control_rate_hz"],
                      config.shared["vehicle.corner_x"], event_start=0.5, length=4.0)[None]
    unbounded = run(preset_config("realistic", sets=["strut_controller.barrier_gain=0.0"]), "sliding", road)
    sliding = run(config, "sliding", road)
    assert np.all(unbounded.counters[0, 1] > 0.05)
    assert np.abs(unbounded.traces["stroke"][0]).max() > smax
    assert np.abs(sliding.traces["stroke"][0]).max() < smax
    assert sliding.counters[0, 1].tolist() == [0.0] * 4


@pytest.mark.parametrize("name", ["paper", "realistic"])
def test_closed_loop_equilibrium_rests_below_the_reference_by_the_barrier(name):
    """docs/model.md: on psi = 0 the struts deliver F_r - a tan(...), and with no integral action the
    body settles below z_ref by sum_i a tan(pi s_i / (2 s_max)) / (M lambda2)."""
    config = preset_config(name)
    x0, f0, pose = closed_loop_equilibrium(config, "sliding")
    zero = np.zeros(4)
    strokes = m.outputs(x0, zero, zero, zero, parameters.pack(config.shared), f0)[m.Y_STROKE:m.Y_STROKE + 4]
    a = config.nodes["strut_controller"]["barrier_gain"]
    smax = config.shared["strut.stroke_max"]
    lam2 = config.nodes["body_controller"]["lambda2"]
    sag = sum(a * math.tan(math.pi * s / (2 * smax)) for s in strokes) / (config.shared["vehicle.body_mass"] * lam2)
    assert pose[0] == pytest.approx(-sag, rel=1e-6)
    flat = np.zeros((1, int(1.0 * config.shared["control_rate_hz"]) + 1, 4))
    rest = run(config, "sliding", flat, start=(x0[None], f0[None]))
    assert np.abs(rest.traces["heave"][0] - pose[0]).max() < 1e-6
    assert np.abs(rest.traces["heave_acc"][0]).max() < 1e-4


def test_the_paper_preset_survives_its_pothole_event():
    """The documented pothole (the paper preset's event settings) cavitates every strut of the
    passive car, which used to end the run; the passive car and the sliding law now run to the
    end with finite traces and metrics, the passive run counting cavitation at every corner and
    the sliding law, which keeps its struts pressed, less at each."""
    config = preset_config("paper", sets=["road_generator.kind=event", "road_generator.event=pothole"])
    road = scenario_road(config, 2.0)[None]
    sliding = run(config, "sliding", road)
    passive = run(config, "passive", road, start=sliding.start)
    alone = run(config, "passive", road)
    for r in (sliding, passive, alone):
        assert all(np.all(np.isfinite(v)) for v in r.traces.values())
    result = evaluate(config, sliding, passive)
    assert math.isfinite(result["Jc"]) and math.isfinite(result["Ja"])
    cavitation = np.array(result["metrics"]["cavitation_time_s"])
    own = alone.counters[0, 3]
    assert np.all(own > 0.05), own
    assert np.all(cavitation < own), (cavitation, own)


def test_heave_reference_absolute_is_the_default_and_ground_differs():
    """The option off (the default) changes nothing: a short run on the default road equals the
    run with heave_reference = absolute set, to the bit; ground, on the same road, differs."""
    sets = [f"road_generator.power={DEFAULTS['power']}", f"road_generator.seed={DEFAULTS['seed']}"]
    runs = {}
    for option in ("", "absolute", "ground"):
        config = preset_config("paper", sets=sets + ([f"body_controller.heave_reference={option}"] if option else []))
        runs[option] = run(config, "sliding", scenario_road(config, 1.0)[None])
    for name, trace in runs[""].traces.items():
        assert np.array_equal(trace, runs["absolute"].traces[name]), name
    assert not np.array_equal(runs[""].traces["strut_force"], runs["ground"].traces["strut_force"])


@pytest.mark.parametrize("name", ["paper", "realistic"])
def test_ground_heave_rides_a_climb_on_which_the_absolute_one_runs_out(name):
    """A 5 % climb at the road speed (20 m/s: 1 m/s up), through a 60 m vertical curve: holding the
    absolute height, every strut ends on its stop; held above the road, no stroke passes 0.8
    s_c,max (bench/heave_reference.py: 0.44 on the paper preset, its static stroke, 0.53 on the
    realistic one)."""
    strokes, stops = {}, {}
    for reference in ("absolute", "ground"):
        config = preset_config(name, sets=[f"body_controller.heave_reference={reference}"])
        dt = 1.0 / config.shared["control_rate_hz"]
        road = ramp_road(0.05, config.nodes["road_generator"]["speed"], 5.0, dt, config.shared["vehicle.corner_x"],
                         event_start=0.5, curve_length=60.0)[None]
        result = run(config, "sliding", road)
        strokes[reference] = np.abs(result.traces["stroke"][0]) / config.shared["strut.stroke_max"]
        stops[reference] = result.counters[0, 1]
    assert np.all(stops["absolute"] > 1.0) and np.all(strokes["absolute"][-1] > 1.0)
    assert stops["ground"].tolist() == [0.0] * 4 and strokes["ground"].max() < 0.8


def test_a_payload_sags_either_heave_reference_alike():
    """+100 kg in the plant only (realistic preset, ideal actuator so that the law's own stiffness
    shows): the law has no integral action, so the ground reference's suspension deflection sags
    by Δm g / (M lambda2 + K_b), K_b = sum_i a'(s_i) dl3/dΔz_i the barrier's heave stiffness, as
    the absolute one's heave does (within the tyres' share); the ground reference, which does not
    take the tyres' extra deflection, moves the strokes further."""
    ideal = ["valve.dead_zone_left=0", "valve.dead_zone_right=0", "hysteresis.mu1=1", "hysteresis.mu2=0"]
    sag, moved = {}, {}
    for reference in ("absolute", "ground"):
        sets = ideal + [f"body_controller.heave_reference={reference}"]
        nominal = preset_config("realistic", sets=sets)
        shared = nominal.shared
        mass, smax = shared["vehicle.body_mass"], shared["strut.stroke_max"]
        x0, f0, pose = closed_loop_equilibrium(nominal, "sliding")
        zero = np.zeros(4)
        rest = m.outputs(x0, zero, zero, zero, parameters.pack(shared), f0)[m.Y_STROKE:m.Y_STROKE + 4]
        loaded = preset_config("realistic", sets=sets + [f"vehicle.body_mass={mass + 100.0}"] + [
            f"{s}.model.vehicle.body_mass={mass}" for s in ("body_controller", "strut_controller")])
        end = run(loaded, "sliding", np.zeros((1, 4001, 4)), start=(x0[None], f0[None]))
        stroke = end.traces["stroke"][0, -1]
        l1, l2 = shared["strut.arm_l1"], shared["strut.arm_l2"]
        share = f0 / f0.sum()
        deflection = lambda s: share @ [dz_from_stroke(v, l1, l2) for v in s]  # noqa: E731
        k = math.pi / (2 * smax)
        slope = 90.0 * k / np.cos(k * rest) ** 2
        ratio = np.array([cylinder_kinematics(dz_from_stroke(v, l1, l2), l1, l2)[1] for v in rest])
        expected = -100.0 * shared["vehicle.gravity"] / (mass * 25.0 + slope @ ratio)
        sag[reference] = (end.traces["heave"][0, -1] - pose[0], deflection(stroke) - deflection(rest), expected)
        moved[reference] = (stroke - rest).mean()
    assert sag["ground"][1] == pytest.approx(sag["ground"][2], rel=0.01)
    assert sag["absolute"][0] == pytest.approx(sag["absolute"][2], rel=0.03)
    assert moved["ground"] < moved["absolute"] < 0.0
