"""The staggered housekeeping timers of a node process (statuses, graph scans, the bag's flushes):
their phases, and that a staggered timer calls on its period after its delay and never once
cancelled or destroyed. Its own ROS domain, localhost discovery."""

import time

import pytest

pytest.importorskip("rclpy")

from suspension_ros.node_base import Stagger, StaggeredTimer  # noqa: E402


def test_each_new_timer_takes_the_next_phase_modulo_its_period():
    stagger, epoch, spacing = Stagger(0.061), 100.0, 0.061
    created = [(1.0, epoch), (1.0, 100.004), (0.5, 100.02), (0.02, 100.5), (1.0, 107.3)]
    for n, (period, now) in enumerate(created):
        delay = stagger.delay(period, now)
        assert 0.0 < delay <= period
        off_phase = (now + delay - epoch - n * spacing) % period
        assert min(off_phase, period - off_phase) < 1e-9
    assert stagger.delay(1.0, epoch + 5 * spacing) == pytest.approx(1.0)  # made on its phase: a whole period


@pytest.fixture
def node(ros_domain):
    import rclpy
    from rclpy.clock import Clock, ClockType
    from rclpy.node import Node
    context = rclpy.Context()
    rclpy.init(args=[], context=context, domain_id=ros_domain())
    node = Node("housekeeping_probe", context=context)
    node.steady = Clock(clock_type=ClockType.STEADY_TIME)
    yield node, context
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def test_a_staggered_timer_calls_each_period_after_its_delay_and_never_once_cancelled_or_destroyed(node):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    node, context = node
    calls, never = [], []
    created = time.monotonic()
    StaggeredTimer(node, 0.02, lambda: calls.append(time.monotonic()), 0.05)
    StaggeredTimer(node, 0.02, lambda: never.append(1), 0.3).destroy()
    StaggeredTimer(node, 0.02, lambda: never.append(2), 0.3).cancel()
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    while len(calls) < 3 and time.monotonic() - created < 60.0:  # a hang guard, never the verdict
        executor.spin_once(timeout_sec=0.05)
    while time.monotonic() - created < 0.4:                  # past the destroyed one's start and period
        executor.spin_once(timeout_sec=0.05)
    executor.shutdown()
    assert len(calls) >= 3 and calls[0] >= created + 0.05 + 0.02   # a timer never calls early
    assert never == [] and rclpy.ok(context=context)
