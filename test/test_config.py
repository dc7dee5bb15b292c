"""Configuration: presets, overlays, --set, refusals and the precharge warning."""

import copy
import warnings

import pytest
import yaml

from suspension_config import schema
from suspension_config.loader import ConfigError, ConfigWarning, available_presets, load_config
from suspension_controller import registry
from suspension_controller.closed_loop import ControllerSet
from suspension_controller.template import TEMPLATE
from suspension_plant import parameters

# the paper preset warns on every load; the tests that care record warnings themselves
pytestmark = pytest.mark.filterwarnings("ignore::suspension_config.loader.ConfigWarning")

# corners whose precharge is above static pressure, per preset (docs/model.md: paper's 3 and 4)
EXPECTED_WARNED_CORNERS = {"paper": [3, 4]}


def write(tmp_path, name, content):
    """A YAML file in tmp_path from a dict (dumped) or a string (verbatim)."""
    path = tmp_path / name
    path.write_text(content if isinstance(content, str) else yaml.safe_dump(content))
    return path


def paper_doc():
    """The paper preset as a nested ROS 2 parameter dict, to derive broken presets from."""
    return copy.deepcopy(load_config("paper").to_ros_dict())


def refused(*args, match=(), **kwargs):
    """The message of the ConfigError that load_config raises; checks it names every `match`."""
    with pytest.raises(ConfigError) as info:
        load_config(*args, **kwargs)
    message = str(info.value)
    for text in match:
        assert str(text) in message, message
    return message


# ---- presets

@pytest.mark.parametrize("preset", available_presets())
def test_preset_loads_with_expected_warnings(preset):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        config = load_config(preset)
    ours = [w for w in caught if issubclass(w.category, ConfigWarning)]
    assert [str(w.message) for w in ours] == config.warnings
    expected = EXPECTED_WARNED_CORNERS.get(preset, [])
    assert len(config.warnings) == len(expected)
    for corner, message in zip(expected, config.warnings):
        assert f"corner {corner}" in message and "accumulator.precharge" in message
    # every parameter but the optional model.* overrides, none of which the presets set
    assert set(config.flat()) == {schema.qualified(p.section, p.key) for p in schema.parameters() if not p.optional}


def test_paper_values_are_table_1():
    config = load_config("paper")
    shared = config.shared
    assert shared["vehicle.body_mass"] == 1750.5
    assert shared["vehicle.roll_inertia"] == 550.0
    assert shared["vehicle.pitch_inertia"] == 1848.0
    assert shared["vehicle.corner_x"] == [1.0, 1.0, -1.4, -1.4]
    assert shared["vehicle.corner_y"] == [-0.6, 0.8, 0.8, -0.6]
    assert shared["strut.piston_area"] == 1.256e-3
    assert shared["strut.dead_volume"] == 72.83e-6
    # written "2.0e9" and "4.5e6": YAML 1.1 would read these as strings
    assert shared["strut.bulk_modulus"] == 2.0e9
    assert shared["accumulator.precharge"] == [4.5e6] * 4
    assert shared["tyre.pressure"] == 130.0e3
    assert config["plant.substeps"] == 3 and isinstance(config["plant.substeps"], int)
    assert config["road_generator.iso_class"] == "C"
    assert config.sources == ["preset paper"]


def test_paper_warning_names_corner_precharge_and_static_pressure():
    with pytest.warns(ConfigWarning) as caught:
        load_config("paper")
    messages = [str(w.message) for w in caught]
    assert len(messages) == 2
    assert "corner 3 (rl)" in messages[0] and "3.366 MPa" in messages[0]
    assert "corner 4 (rr)" in messages[1] and "4.418 MPa" in messages[1]
    assert all("precharge 4.5 MPa" in m for m in messages)


def test_precharge_warning_follows_the_config():
    assert load_config(sets=["accumulator.precharge=[3e6, 3e6, 3e6, 3e6]"]).warnings == []
    config = load_config(sets=["accumulator.precharge=[9e6, 3e6, 3e6, 3e6]"])
    assert len(config.warnings) == 1 and "corner 1 (fr)" in config.warnings[0]
    assert "--set accumulator.precharge" in config.warnings[0]


def test_plant_keys_are_all_declared():
    assert set(parameters.PLANT_KEYS) <= set(schema.params(schema.SHARED))
    assert all(p.description and p.section in schema.sections() for p in schema.parameters())


def test_controller_sections_hold_every_registered_setting_and_the_model_overrides():
    for section in ("body_controller", "strut_controller"):
        keys = set(schema.params(section))
        settings = {s.key for name in registry.names() for s in registry.get(name).settings_table(section)}
        overrides = {"model." + key for key in schema.params(schema.SHARED)}
        scoped = {f"{name}.{key}" for name in registry.names()   # for one controller only, if it has the section
                  for key in {s.key for s in registry.get(name).settings_table(section)} | (
                      overrides if registry.get(name).settings_table(section) else set())}
        assert keys == settings | overrides | scoped
        assert all(schema.lookup(section, key).optional for key in scoped)
    row = schema.lookup("strut_controller", "time_constant")
    assert (row.default, row.min, row.min_exclusive, row.max, row.read_only) == (0.01, 0.0, True, 1.0, False)
    assert row.description.endswith("(controllers: sliding, adaptive, skyhook)")
    override = schema.lookup("body_controller", "model.vehicle.body_mass")
    assert override.optional and not override.required and override.read_only and override.range_text() == "> 0"


def test_a_controller_registered_after_import_is_first_class():
    key = "strut_controller.template.time_constant"
    names, table = registry.names(), schema.parameters()
    refused(sets=[f"{key}=0.05"], match=[f"--set {key}=0.05", "unknown key"])
    registry.register(TEMPLATE)
    try:
        row = schema.lookup("strut_controller", "template.time_constant")
        assert row in schema.parameters() and row.description.endswith("(controllers: template)")
        assert load_config()[key] == 0.02                 # no preset sets it: the law's default
        config = load_config(sets=[f"{key}=0.05"])
        assert config[key] == 0.05
        assert ControllerSet.build(config, "template").strut.settings["template.time_constant"] == 0.05
        refused(sets=[f"{key}=0"], match=[f"--set {key}=0", key, "must be > 0"])
        refused(sets=[f"{key}=fast"], match=[f"--set {key}=fast", key, "expected a number"])
    finally:
        registry.unregister("template")
    assert registry.names() == names and schema.parameters() == table
    refused(sets=[f"{key}=0.05"], match=[f"--set {key}=0.05", "unknown key"])


def test_a_preset_may_leave_controller_settings_to_their_laws(tmp_path):
    doc = paper_doc()
    del doc["strut_controller"]
    config = load_config(write(tmp_path, "no_strut_settings.yaml", doc))
    assert config.section("strut_controller") == load_config("paper").section("strut_controller")
    assert config["strut_controller.barrier_gain"] == 90.0 and config["strut_controller.held_command"] == "exact"


def test_unknown_preset_name():
    refused("no_such_preset", match=["no_such_preset", "paper"])


# ---- overlays

def test_set_targets_shared_and_node_sections():
    config = load_config(sets=["vehicle.body_mass=1800", "control_rate_hz=500",
                               "road_generator.power=0.1", "orifice.area=1e-9",
                               "vehicle.corner_x=[1,1,-1.5,-1.5]", "road_generator.kind=iso8608",
                               "plant.substeps=4"])
    assert config.shared["vehicle.body_mass"] == 1800.0
    assert isinstance(config.shared["vehicle.body_mass"], float)  # an int is taken as a float
    assert config.shared["control_rate_hz"] == 500.0
    assert config.shared["orifice.area"] == 1e-9
    assert config.shared["vehicle.corner_x"] == [1.0, 1.0, -1.5, -1.5]
    assert config.section("road_generator")["power"] == 0.1
    assert config.section("road_generator")["kind"] == "iso8608"
    assert config.section("plant")["substeps"] == 4
    assert config.node_parameters("plant")["vehicle.body_mass"] == 1800.0
    assert config.sources[-1] == "--set plant.substeps=4"


def test_partial_params_file_overlays(tmp_path):
    overlay = write(tmp_path, "overlay.yaml", {
        "/**": {"ros__parameters": {"vehicle": {"body_mass": 1600}, "strut.transmission": "virtual_work"}},
        "metrics": {"ros__parameters": {"warmup": 2}}})
    paper = load_config("paper")
    config = load_config("paper", params_files=[overlay], sets=["metrics.warmup=3"])
    assert config.shared["vehicle.body_mass"] == 1600.0
    assert config.shared["strut.transmission"] == "virtual_work"
    assert config["metrics.warmup"] == 3.0  # --set comes after the params file
    changed = {k for k in paper.flat() if paper.flat()[k] != config.flat()[k]}
    assert changed == {"vehicle.body_mass", "strut.transmission", "metrics.warmup"}
    assert config.sources == ["preset paper", str(overlay), "--set metrics.warmup=3"]


def test_floats_without_a_dot_or_exponent_sign(tmp_path):
    # YAML 1.1 reads 1e-3 and 5e2 as strings; ROS 2 reads them as doubles, and so must we
    path = write(tmp_path, "floats.yaml", "road_generator:\n  ros__parameters:\n"
                                          "    power: 1e-3\n    gain: 5E-4\n    speed: 2e1\n")
    config = load_config(params_files=[path])
    assert (config["road_generator.power"], config["road_generator.gain"],
            config["road_generator.speed"]) == (1e-3, 5e-4, 20.0)


def test_preset_from_another_config_dir(tmp_path):
    (tmp_path / "custom.yaml").write_text(load_config("paper").to_ros_yaml())
    assert available_presets(tmp_path) == ["custom"]
    assert load_config("custom", config_dir=tmp_path).flat() == load_config("paper").flat()


def test_round_trip_through_ros_yaml(tmp_path):
    config = load_config("paper", sets=["road_generator.seed=7", "vehicle.gravity=9.8"])
    dumped = write(tmp_path, "dump.yaml", config.to_ros_yaml())
    again = load_config(dumped)
    assert again.flat() == config.flat()
    assert {k: type(v) for k, v in again.flat().items()} == {k: type(v) for k, v in config.flat().items()}
    assert again.warnings == [w.replace("preset paper", str(dumped)) for w in config.warnings]


# ---- refusals: one ConfigError naming the source and the key

def test_unknown_key_in_file_suggests_the_closest(tmp_path):
    path = write(tmp_path, "typo.yaml", {"/**": {"ros__parameters": {"vehicle": {"body_mas": 1800.0}}}})
    refused(params_files=[path], match=[path, "vehicle.body_mas", "did you mean 'vehicle.body_mass'"])


def test_shared_key_in_a_node_section_is_refused(tmp_path):
    path = write(tmp_path, "misplaced.yaml", {"plant": {"ros__parameters": {"vehicle": {"body_mass": 1.0}}}})
    refused(params_files=[path], match=[path, "plant.vehicle.body_mass", "belongs in section '/**'"])


def test_unknown_key_in_set_suggests_the_closest():
    refused(sets=["road_generator.powr=0.1"], match=["--set road_generator.powr=0.1",
                                                      "did you mean 'road_generator.power'"])
    refused(sets=["power=0.1"], match=["--set power=0.1", "did you mean 'road_generator.power'"])


def test_missing_key_in_preset(tmp_path):
    doc = paper_doc()
    del doc["/**"]["ros__parameters"]["tyre"]["damping"]
    del doc["metrics"]
    path = write(tmp_path, "incomplete.yaml", doc)
    refused(path, match=[path, "missing 2", "tyre.damping", "metrics.warmup"])


@pytest.mark.parametrize("assignment, problem", [
    ("vehicle.body_mass=heavy", "expected a number"),
    ("vehicle.body_mass=true", "expected a number"),
    ("vehicle.body_mass=.nan", "finite"),
    ("vehicle.corner_x=[1, 1, -1.4]", "list of 4"),
    ("vehicle.corner_x=[1, 1, -1.4, x]", "element 4"),
    ("accumulator.precharge=1e6", "list of 4"),
    ("plant.substeps=2.5", "expected an integer"),
    ("road_generator.seed=true", "expected an integer"),
    ("road_generator.kind=3", "expected a string"),
])
def test_wrong_type(assignment, problem):
    refused(sets=[assignment], match=[f"--set {assignment}", assignment.split("=")[0], problem])


@pytest.mark.parametrize("assignment, problem", [
    ("vehicle.body_mass=0", "> 0"),
    ("strut.stroke_max=-0.01", "> 0"),
    ("control_rate_hz=0", "> 0"),
    ("accumulator.precharge=[4.5e6, 0, 4.5e6, 4.5e6]", "element 2"),
    ("hysteresis.mu1=-0.1", ">= 0"),
    ("hysteresis.exponent=0.5", ">= 1"),
    ("valve.max_flow=0", "> 0"),
    ("valve.dead_zone_left=0.01", "in [-1, 0]"),
    ("valve.dead_zone_right=1.5", "in [0, 1]"),
    ("valve.dead_zone_slope=0", "> 0"),
    ("plant.substeps=0", ">= 1"),
    ("road_generator.power=-1e-3", "in [0, 1e+06]"),
    ("road_generator.power=2e6", "in [0, 1e+06]"),
    ("road_generator.seed=-1", ">= 0"),
    ("metrics.warmup=-0.1", ">= 0"),
    ("strut.transmission=ideal", "one of paper, virtual_work"),
    ("road_generator.kind=flat", "one of paper, iso8608, event"),
    ("road_generator.iso_class=Z", "one of A, B"),
    ("road_generator.event=ramp", "one of bump, pothole, step, sine_sweep"),
])
def test_out_of_range(assignment, problem):
    refused(sets=[assignment], match=[f"--set {assignment}", assignment.split("=")[0], problem])


def test_out_of_range_in_file(tmp_path):
    path = write(tmp_path, "negative.yaml", {"road_generator": {"ros__parameters": {"speed": -5.0}}})
    refused(params_files=[path], match=[path, "road_generator.speed", "> 0", "-5.0"])


def test_cross_field_dead_volume(tmp_path):
    path = write(tmp_path, "small_v0.yaml", {"/**": {"ros__parameters": {"strut": {"dead_volume": 1e-5}}}})
    refused(params_files=[path], match=[path, "strut.dead_volume", "strut.piston_area * strut.stroke_max",
                                        "strut.piston_area, strut.stroke_max from preset paper"])


def test_cross_field_mu_sum():
    refused(sets=["hysteresis.mu1=0.7"], match=["--set hysteresis.mu1=0.7", "hysteresis.mu1 + hysteresis.mu2 = 1"])
    config = load_config(sets=["hysteresis.mu1=0.7", "hysteresis.mu2=0.3"])
    assert config.shared["hysteresis.mu2"] == 0.3


def test_cross_field_sweep_order():
    refused(sets=["road_generator.sweep_start_hz=20"],
            match=["--set road_generator.sweep_start_hz=20", "sweep_start_hz < road_generator.sweep_end_hz"])


@pytest.mark.parametrize("rate, whole", [(1000.5, False), (3.0, False), (1024.0, False), (0.5, False), (1e300, False),
                                         (1000.0, True), (500.0, True), (2000.0, True), (1.0, True), (1e9, True)])
def test_control_rate_is_a_whole_number_of_hertz_with_a_whole_period_in_nanoseconds(tmp_path, rate, whole):
    # 1e9 / rate whole: 1000 Hz -> 1 000 000 ns; 1024 Hz -> 976 562.5 ns, 3 Hz -> 333 333 333.3 ns
    path = write(tmp_path, "rate.yaml", {"/**": {"ros__parameters": {"control_rate_hz": rate}}})
    if whole:
        assert load_config(sets=[f"control_rate_hz={rate!r}"]).shared["control_rate_hz"] == rate
        return
    for kwargs, source in ((dict(sets=[f"control_rate_hz={rate!r}"]), f"--set control_rate_hz={rate!r}"),
                           (dict(params_files=[path]), str(path))):
        refused(**kwargs, match=[source, "control_rate_hz", "a whole number of hertz that divides 1e9"])


def test_no_static_equilibrium_is_refused():
    refused(sets=["strut.stroke_max=0.01"], match=["--set strut.stroke_max=0.01", "static equilibrium",
                                                   "corner 1", "s_c,max"])
    # a load the tyres cannot carry at any deflection
    refused(sets=["vehicle.body_mass=20000"], match=["--set vehicle.body_mass=20000", "static equilibrium"])


def test_without_the_rest_check_neither_refusal_nor_warnings():
    """rest_check=False (a node that never uses the rest state) loads what only the equilibrium
    refuses, without the precharge warnings the paper preset otherwise gives, and the same values."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        unchecked = load_config(sets=["strut.stroke_max=0.01"], rest_check=False)
        plain = load_config(rest_check=False)
    assert unchecked.shared["strut.stroke_max"] == 0.01
    assert plain.warnings == [] and not [w for w in caught if issubclass(w.category, ConfigWarning)]
    checked = load_config()
    assert len(checked.warnings) == 2 and plain.to_ros_yaml() == checked.to_ros_yaml()


@pytest.mark.parametrize("text, problem", [
    ("/**:\n  ros__parameters:\n    vehicle: {body_mass: 1800\n", "invalid YAML"),
    ("/**:\n  ros__parameters:\n    control_rate_hz: 1.0\n    control_rate_hz: 2.0\n", "duplicate key"),
    ("- 1\n- 2\n", "expected a mapping of sections"),
    ("plant: 3\n", "section 'plant' must be a mapping"),
    ("plant:\n  substeps: 3\n", "single key 'ros__parameters'"),
    ("plant:\n  ros__parameters: [1, 2]\n", "ros__parameters must be a mapping"),
    ("plnat:\n  ros__parameters:\n    substeps: 3\n", "did you mean 'plant'"),
])
def test_malformed_file(tmp_path, text, problem):
    path = write(tmp_path, "bad.yaml", text)
    refused(params_files=[path], match=[path, problem])


def test_missing_files(tmp_path):
    refused(params_files=[tmp_path / "absent.yaml"], match=[tmp_path / "absent.yaml", "no such file"])
    refused(tmp_path / "absent.yaml", match=[tmp_path / "absent.yaml", "no such file"])


def test_set_needs_key_and_value():
    refused(sets=["vehicle.body_mass"], match=["--set vehicle.body_mass", "key=value"])


@pytest.mark.parametrize("command", ["simulate", "run", "sweep"])
def test_a_setting_the_law_refuses_is_a_config_error_before_anything_runs(command, tmp_path, capsys):
    # the schema's range lets T_L = 0.5 ms through; the law refuses it (below the 1 ms period)
    from suspension_sil.cli import main as cli
    code = cli([command, "--set", "strut_controller.time_constant=0.0005", "--duration", "1",
                "--out", str(tmp_path / "out")] + (["--values", "0.01"] if command == "sweep" else []))
    err = capsys.readouterr().err
    assert code == 2, err
    assert "configuration error: strut_controller.time_constant: refused by controller 'sliding'" in err
    assert "control period" in err and "Traceback" not in err
    assert not (tmp_path / "out" / "run.mcap").exists()  # no graph was launched



def test_run_refuses_a_body_law_that_reads_the_strokes(tmp_path, capsys):
    """heave_reference = ground needs the strokes in the body law, which the graph's body node does
    not receive: run refuses it before any node starts; simulate offers it."""
    from suspension_sil.cli import main as cli
    args = ["--set", "body_controller.heave_reference=ground", "--duration", "1"]
    assert cli(["run", *args, "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert "body_controller: the body law of controller 'sliding' reads the strokes" in err and "Traceback" not in err
    assert not (tmp_path / "run" / "run.mcap").exists()
    assert cli(["simulate", *args, "--out", str(tmp_path / "simulate")]) == 0

def test_law_refusals_name_every_key_they_involve():
    from suspension_controller.closed_loop import SettingRefused, check_controllers
    config = load_config("paper", sets=["strut_controller.adaptive.nominal_gain=6"])
    check_controllers(config, ["sliding", "not-a-controller"])  # sliding ignores the adaptive keys
    with pytest.raises(SettingRefused) as info:
        check_controllers(config, ["sliding", "adaptive"])
    assert str(info.value).startswith("strut_controller.adaptive.nominal_gain, strut_controller.adaptive.gain_min, "
                                      "strut_controller.adaptive.gain_max: refused by controller 'adaptive'")
