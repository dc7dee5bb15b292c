"""Settings for one controller only: a controller section's ``<controller>.<key>`` entries hold for
that controller in place of ``<key>`` (`ControllerSpec.own_section`), so that two controllers can
be compared with different values of one key (the switching term on the sliding law alone). The
batch runs are checked against runs configured with the plain key for that controller alone."""

import numpy as np
import pytest

from support import preset_config
from suspension_config.loader import ConfigError
from suspension_config.scenario import scenario_road
from suspension_controller import registry
from suspension_controller.closed_loop import ControllerSet, SettingRefused
from suspension_controller.registry import ControllerSpec
from suspension_controller.settings import setting
from suspension_controller.sliding import SlidingStrutLaw
from suspension_sil.simulate import run

SWITCHING = ("switching_gain=5e4", "boundary_layer=100")   # h (1/T_L + K/Phi) = 0.6: the sampled loop holds
DURATION = 0.6


def test_an_entry_scoped_to_a_controller_replaces_the_key_for_it_alone():
    given = {"time_constant": 0.01, "sliding.time_constant": 0.02, "adaptive.time_constant": 0.03,
             "adaptive.force_scale": 5000.0, "adaptive.adaptive.force_scale": 4000.0,
             "sliding.model.vehicle.body_mass": 1800.0, "model.vehicle.body_mass": 1700.0}
    sliding = registry.get("sliding").own_section("strut_controller", given)
    assert sliding == {"time_constant": 0.02, "adaptive.force_scale": 5000.0, "model.vehicle.body_mass": 1800.0}
    adaptive = registry.get("adaptive").own_section("strut_controller", given)
    # adaptive.force_scale is a setting of its own (not scoped); adaptive.adaptive.force_scale scopes it
    assert adaptive == {"time_constant": 0.03, "adaptive.force_scale": 4000.0, "model.vehicle.body_mass": 1700.0}
    assert registry.get("skyhook").own_section("strut_controller", given) == {
        "time_constant": 0.01, "adaptive.force_scale": 5000.0, "model.vehicle.body_mass": 1700.0}


def test_the_loader_takes_a_scoped_setting_and_refuses_one_the_controller_does_not_have():
    config = preset_config(sets=[f"strut_controller.sliding.{s}" for s in SWITCHING])
    assert config["strut_controller.sliding.switching_gain"] == 5e4
    assert config["strut_controller.switching_gain"] == 0.0
    assert "sliding:\n      switching_gain: 50000.0" in config.to_ros_yaml()   # nested, as ROS 2 YAML nests it
    with pytest.raises(ConfigError, match="strut_controller.passive.switching_gain: unknown key"):
        preset_config(sets=["strut_controller.passive.switching_gain=5e4"])   # passive has no switching term
    with pytest.raises(ConfigError, match="strut_controller.nosuch.time_constant: unknown key"):
        preset_config(sets=["strut_controller.nosuch.time_constant=0.02"])
    with pytest.raises(ConfigError, match="must be in"):
        preset_config(sets=["strut_controller.sliding.time_constant=2"])   # the key's own range


def test_a_refused_scoped_setting_is_named_as_given():
    config = preset_config(sets=["strut_controller.sliding.time_constant=1e-4"])   # below the control period
    with pytest.raises(SettingRefused, match=r"^strut_controller\.sliding\.time_constant: refused by controller"):
        ControllerSet.build(config, "sliding")
    assert ControllerSet.build(config, "adaptive").strut.time_constant == 0.01


def test_registration_refuses_a_name_or_key_that_would_read_two_ways():
    with pytest.raises(ValueError, match="identifier other than 'model'"):
        registry.register(ControllerSpec("model", "", None, SlidingStrutLaw))
    with pytest.raises(ValueError, match="identifier"):
        registry.register(ControllerSpec("my-law", "", None, SlidingStrutLaw))

    class Ambiguous(SlidingStrutLaw):   # has time_constant already
        SETTINGS = SlidingStrutLaw.SETTINGS + (setting("ambiguous.time_constant", 0.02, "s", "reads as scoped"),)

    with pytest.raises(ValueError, match="reads as setting 'time_constant' of controller 'ambiguous'"):
        registry.register(ControllerSpec("ambiguous", "", None, Ambiguous))
    assert "ambiguous" not in registry.names() and "model" not in registry.names()


def _heave(config, controller):
    return run(config, controller, scenario_road(config, DURATION)[None]).traces["heave_acc"][0]


def test_the_switching_term_on_the_sliding_law_alone():
    scoped = preset_config(sets=[f"strut_controller.sliding.{s}" for s in SWITCHING])
    plain = preset_config(sets=[f"strut_controller.{s}" for s in SWITCHING])
    none = preset_config()
    assert np.array_equal(_heave(scoped, "sliding"), _heave(plain, "sliding"))
    assert np.array_equal(_heave(scoped, "adaptive"), _heave(none, "adaptive"))
    assert not np.array_equal(_heave(scoped, "sliding"), _heave(none, "sliding"))   # the term does something
