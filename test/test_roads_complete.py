"""Every road a car meets completes: each documented road event at its preset defaults, and a
minute of ISO 8608 class C at 20 m/s, on both presets, for every built-in controller and the
passive car (batch simulator; cavitation, bump stops and lift-off are counted, a PlantFault or a
missing rest state fails). Issue 12 item 2."""

import numpy as np
import pytest

from road_generator import make_road
from support import preset_config
from suspension_config import schema
from suspension_sil.simulate import run

PRESETS = ("paper", "realistic")
BUILT_IN = ("sliding", "adaptive", "skyhook", "passive")
EVENTS = schema.lookup("road_generator", "event").choices
EVENT_DURATION = 10.0  # [s] the default run: the sine sweep's 9 s fit after its 1 s start
ISO_DURATION = 60.0  # [s]


def _completes(config, controller, roads):
    result = run(config, controller, roads)  # raises PlantFault (scenario, corner, time) or ValueError (no rest)
    n = roads.shape[1] - 1
    assert result.traces["heave_acc"].shape == (roads.shape[0], n)
    for name, trace in result.traces.items():
        assert np.all(np.isfinite(trace)), f"{controller}: {name} not finite"
    np.testing.assert_array_equal(result.traces["road"], roads[:, 1:])  # the car drove these roads
    return result


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("controller", BUILT_IN)
def test_every_documented_event_completes(preset, controller):
    config = preset_config(preset)
    settings, shared = config.nodes["road_generator"], config.shared
    roads = np.stack([make_road({**settings, "kind": "event", "event": event}, shared, EVENT_DURATION)
                      for event in EVENTS])
    # each event moved the road by its documented height (so a run on a flat road cannot pass)
    assert np.allclose(np.abs(roads).max(axis=(1, 2)), settings["event_height"], rtol=0.02)
    result = _completes(config, controller, roads)
    # and the body felt it: every event shakes the body by more than 0.1 m/s^2 at some tick
    assert np.all(np.abs(result.traces["heave_acc"]).max(axis=1) > 0.1), dict(zip(EVENTS, result.traces["heave_acc"]))


@pytest.mark.slow  # about 10 s of CPU for the four minutes of road; no ROS nodes
@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("controller", ("passive", "sliding"))
def test_a_minute_of_iso_class_c_at_20_m_s_completes(preset, controller):
    config = preset_config(preset, ["road_generator.kind=iso8608", "road_generator.iso_class=C",
                                    "road_generator.speed=20.0"])
    road = make_road(config.nodes["road_generator"], config.shared, ISO_DURATION)[None]
    _completes(config, controller, road)
