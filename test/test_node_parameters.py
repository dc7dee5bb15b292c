"""A node declares its parameters from their `Param`s: the ROS 2 descriptor gives the description
with the unit, the type, read-only and the range (a strict bound, which a ROS range cannot say, in
additional_constraints), and a value given at start or set at run time is checked by
`Param.normalise`. A strut controller built in-process (not started, nothing spun), in a ROS
domain of its own."""

import math

import pytest

pytest.importorskip("rclpy")

from suspension_controller import registry  # noqa: E402
from suspension_controller.template import TEMPLATE  # noqa: E402
from suspension_ros import topics as T  # noqa: E402


@pytest.fixture(scope="module")
def ros(ros_domain):
    import rclpy
    rclpy.init(args=[], domain_id=ros_domain())
    yield
    rclpy.try_shutdown()


@pytest.fixture
def strut(ros):
    """make(*params): a strut controller of /fr with -p params that does not configure itself."""
    from suspension_ros.nodes.strut_controller import StrutController
    made = []

    def make(*params, files=()):
        args = ["--ros-args", "-r", "__ns:=/fr", "-p", "autostart:=false"]
        for f in files:
            args += ["--params-file", str(f)]
        for p in params:
            args += ["-p", p]
        made.append(StrutController(args=args, cli_args=args))
        return made[-1]
    yield make
    for node in made:
        node.destroy_node()


def _described(node, name):
    from rcl_interfaces.msg import ParameterType
    d = node.describe_parameter(name)
    ranges = [(r.from_value, r.to_value) for r in (*d.floating_point_range, *d.integer_range)]
    kind = {v: k for k, v in vars(ParameterType).items() if k.startswith("PARAMETER_")}[d.type]
    return kind, d.description, d.read_only, ranges, d.additional_constraints


def test_descriptors_say_type_unit_range_and_read_only(strut):
    node = strut()
    kind, description, read_only, ranges, constraints = _described(node, "time_constant")   # a law setting
    assert (kind, read_only, ranges, constraints) == ("PARAMETER_DOUBLE", False, [(0.0, 1.0)], "in (0, 1]")
    assert "T_L" in description and description.endswith("[s]")
    kind, description, read_only, ranges, constraints = _described(node, "vehicle.body_mass")  # shared
    assert (kind, read_only, ranges, constraints) == ("PARAMETER_DOUBLE", True, [(0.0, math.inf)], "> 0")
    assert description.endswith("[kg]")
    assert _described(node, "corner")[::2] == ("PARAMETER_STRING", True, "one of fr, fl, rl, rr")
    assert _described(node, "autostart")[::2] == ("PARAMETER_BOOL", True, "")
    assert _described(node, "controller")[4] == "one of " + ", ".join(registry.names())
    # every node: the preset, the run's duration and the graph
    assert _described(node, "duration")[::2] == ("PARAMETER_DOUBLE", True, ">= 1e-06")
    assert _described(node, "graph")[0] == "PARAMETER_STRING_ARRAY"
    assert node.param("graph") == T.node_keys() and node.param("preset") == "paper"
    # an optional override the files do not set is not declared
    assert not node.has_parameter("model.vehicle.body_mass")


def test_values_given_at_start_are_checked(strut):
    node = strut("time_constant:=0.02", "corner:=fr")
    assert node.param("time_constant") == 0.02 and node.config["strut_controller.time_constant"] == 0.02
    with pytest.raises(SystemExit, match="parameter corner: must be one of fr, fl, rl, rr, got 'left'"):
        strut("corner:=left")
    with pytest.raises(SystemExit, match="strut_controller.time_constant: must be in \\(0, 1\\], got 0.0"):
        strut("time_constant:=0.0")


def test_values_set_at_run_time_are_checked(strut):
    from rclpy.parameter import Parameter
    node = strut()

    def reason(name, value):
        (result,) = node.set_parameters([Parameter(name, value=value)])
        return None if result.successful else result.reason

    assert "time_constant: must be in (0, 1], got 0.0" in reason("time_constant", 0.0)   # strict bound: ours
    assert "read-only" in reason("duration", 5.0)
    assert "read-only" in reason("vehicle.body_mass", 1800.0)
    assert reason("time_constant", 0.02) is None and node.param("time_constant") == 0.02


def test_a_controller_registered_later_has_its_settings_declared(strut):
    registry.register(TEMPLATE)
    try:
        node = strut("controller:=template", "template.time_constant:=0.05")
        assert node.param("template.time_constant") == 0.05
        assert _described(node, "template.time_constant")[2:] == (False, [(0.0, math.inf)], "> 0")
        assert "template" in _described(node, "controller")[4]
    finally:
        registry.unregister("template")


def test_a_node_takes_the_settings_scoped_to_its_controller(strut, tmp_path):
    overlay = tmp_path / "scoped.yaml"
    overlay.write_text("strut_controller:\n  ros__parameters:\n    boundary_layer: 400.0\n"
                       "    sliding:\n      switching_gain: 5.0e4\n    adaptive:\n      switching_gain: 7.0e4\n")
    got = {c: strut(f"controller:={c}", files=[overlay]) for c in ("sliding", "adaptive", "skyhook")}
    assert {c: n.param("switching_gain") for c, n in got.items()} == {"sliding": 5e4, "adaptive": 7e4, "skyhook": 0.0}
    assert all(n.param("boundary_layer") == 400.0 for n in got.values())
    assert not got["sliding"].has_parameter("sliding.switching_gain")   # one name per setting on a node
    assert got["sliding"].swap.check({"switching_gain": 6e4}) is None   # changed at run time under its own name


def test_only_a_node_that_uses_the_rest_state_refuses_a_car_without_one(strut):
    """A strut controller (it solves the closed-loop rest) refuses a car with no static
    equilibrium, naming it; the road generator, which never uses the rest state, loads it."""
    from suspension_ros.nodes.road_generator import RoadGenerator
    with pytest.raises(SystemExit, match="configuration error: .*strut.stroke_max.*no static equilibrium"):
        strut("strut.stroke_max:=0.01")
    args = ["--ros-args", "-p", "strut.stroke_max:=0.01", "-p", "duration:=0.1"]
    road = RoadGenerator(args=args, cli_args=args)
    try:
        assert road.config.shared["strut.stroke_max"] == 0.01 and road.config.warnings == []
    finally:
        road.destroy_node()
