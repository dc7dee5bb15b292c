"""How well the graph holds real time (`run --realtime`): the share of ticks stepped later than a
period after they were due, and the 99th percentile of the lateness (jitter), for the composed
graph at 1 kHz and the multi-process graph at 500 Hz, default scenario.

    python bench/realtime_hold.py [--duration 20]

The last line reads `1 kHz composed: late L %, p99 jitter J ms; 500 Hz multi-process: late L2 %,
p99 jitter J2 ms`.
"""

import argparse

from _common import graph_run


def hold(composed, rate_hz, duration):
    """(% of ticks late by more than a period, p99 jitter [ms], real-time factor) of one run."""
    report, _, _ = graph_run(composed, duration, [f"control_rate_hz={rate_hz}"], realtime=True)
    timing, ticks = report["timing"], int(round(duration * rate_hz))
    return 100.0 * timing["deadline_misses"] / ticks, 1e3 * timing["jitter_p99_s"], report["real_time_factor"]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=20.0, help="simulated seconds per run (default 20)")
    args = p.parse_args(argv)
    late, jitter, rtf = hold(True, 1000, args.duration)
    print(f"1 kHz composed: real-time factor {rtf:.3f}")
    late2, jitter2, rtf2 = hold(False, 500, args.duration)
    print(f"500 Hz multi-process: real-time factor {rtf2:.3f}")
    print(f"1 kHz composed: late {late:.2f} %, p99 jitter {jitter:.2f} ms; "
          f"500 Hz multi-process: late {late2:.2f} %, p99 jitter {jitter2:.2f} ms")


if __name__ == "__main__":
    main()
