"""How well the graph holds real time (`run --realtime`): the share of ticks stepped later than a
period after they were due, and the 99th percentile of the lateness (jitter), for the composed
graph at 1 kHz and the multi-process graph at 500 Hz, default scenario.

    python bench/realtime_hold.py [--duration 20]

Before it, what two of the graph's periodic costs would be without their remedies (node_base,
lockstep): a full garbage collection of the heap a node's start leaves, before and after
`gc.freeze`; and the 99th percentile of 20 000 ticks' lateness by numpy over every tick against
`lockstep.Lateness`'s histogram.

The last line reads `1 kHz composed: late L %, p99 jitter J ms; 500 Hz multi-process: late L2 %,
p99 jitter J2 ms`.
"""

import argparse
import gc
import importlib
import time

import numpy as np

from _common import graph_run

NODE_MODULES = ("scipy.optimize",) + tuple(f"suspension_ros.nodes.{name}" for name in (
    "plant", "metrics", "strut_controller", "body_controller", "road_generator"))
TICKS = 20_000


def hold(composed, rate_hz, duration):
    """(% of ticks late by more than a period, p99 jitter [ms], real-time factor) of one run."""
    report, _, _ = graph_run(composed, duration, [f"control_rate_hz={rate_hz}"], realtime=True)
    timing, ticks = report["timing"], int(round(duration * rate_hz))
    return 100.0 * timing["deadline_misses"] / ticks, 1e3 * timing["jitter_p99_s"], report["real_time_factor"]


def collection_cost():
    """[s] of a full collection of this process's heap once it holds what the nodes import, and of
    one after `gc.freeze` (this process's heap is frozen from then on)."""
    for name in NODE_MODULES:
        importlib.import_module(name)
    start = time.perf_counter()
    gc.collect()
    full = time.perf_counter() - start
    gc.freeze()
    start = time.perf_counter()
    gc.collect()
    return full, time.perf_counter() - start


def percentile_cost():
    """[s] of one status's p99 of TICKS latenesses: numpy over every tick, the histogram."""
    from suspension_ros.lockstep import Lateness
    values = np.random.default_rng(1).lognormal(np.log(2e-4), 1.0, TICKS)
    lateness = Lateness()
    for v in values:
        lateness.add(float(v))
    timed = []
    for p99 in (lambda: np.percentile(values, 99), lateness.p99):
        start = time.perf_counter()
        for _ in range(20):
            p99()
        timed.append((time.perf_counter() - start) / 20)
    return timed


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=20.0, help="simulated seconds per run (default 20)")
    args = p.parse_args(argv)
    late, jitter, rtf = hold(True, 1000, args.duration)
    print(f"1 kHz composed: real-time factor {rtf:.3f}")
    late2, jitter2, rtf2 = hold(False, 500, args.duration)
    print(f"500 Hz multi-process: real-time factor {rtf2:.3f}")
    full, frozen = collection_cost()
    numpy_p99, histogram_p99 = percentile_cost()
    print(f"a full garbage collection of a node's start heap: {1e3 * full:.0f} ms, {1e3 * frozen:.1f} ms once frozen; "
          f"the p99 of {TICKS} ticks: numpy {1e3 * numpy_p99:.2f} ms, the histogram {1e3 * histogram_p99:.3f} ms")
    print(f"1 kHz composed: late {late:.2f} %, p99 jitter {jitter:.2f} ms; "
          f"500 Hz multi-process: late {late2:.2f} %, p99 jitter {jitter2:.2f} ms")


if __name__ == "__main__":
    main()
