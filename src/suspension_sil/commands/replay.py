"""`suspension-sil replay FILE`: publish a bag's messages as recorded (like `ros2 bag play`)."""

import os
import sys

from suspension_config.scenario import number, option
from suspension_ros.launch import domain_id, environment_domain_id, own_participant_discovery

from ..cli import BAD_INPUT, FAILED, INTERRUPTED, OK, add_live_option, print_result

POSITIVE, NON_NEGATIVE = number(min=0.0, min_exclusive=True), number(min=0.0)


def add_parser(sub):
    p = sub.add_parser("replay", help="publish a bag's messages as recorded (rate, offsets, loop, remaps, /clock, "
                                      "pause/resume/step services)",
                       description="Anything after --ros-args goes to the player node (remaps, node name, ...).")
    p.add_argument("file", help="the .mcap file (or a rosbag2 bag folder)")
    p.add_argument("--topics", nargs="+", default=None, metavar="T", help="play only these topics (default all)")
    p.add_argument("--exclude", nargs="+", default=[], metavar="T", help="leave these topics out")
    p.add_argument("--remap", action="append", default=[], metavar="FROM:=TO",
                   help="publish recorded topic FROM as TO (repeatable)")
    p.add_argument("--rate", type=POSITIVE, default=1.0, help="playback speed factor (default %(default)g)")
    p.add_argument("--start-offset", type=NON_NEGATIVE, default=0.0, metavar="S",
                   help="start S seconds (of the time base) after the bag's first message")
    p.add_argument("--duration", type=POSITIVE, default=None, metavar="S", help="play S seconds (default: to the end)")
    p.add_argument("--loop", action="store_true", help="start again at the end, until Ctrl-C")
    p.add_argument("--time-base", choices=("auto", "clock", "log"), default="auto",
                   help="clock: the bag's own /clock (sim time); log: log time (rosbag2's); auto: clock when "
                        "the bag has /clock (default)")
    p.add_argument("--clock", type=NON_NEGATIVE, default=0.0, metavar="HZ",
                   help="publish a /clock at HZ of playback time (for bags without one; a recorded /clock is "
                        "played as recorded)")
    p.add_argument("--follow-clock", action="store_true",
                   help="pace by an external /clock (e.g. a lockstep plant) instead of wall time")
    p.add_argument("--lookahead", type=NON_NEGATIVE, default=0.002, metavar="S",
                   help="with --follow-clock: play this far ahead of the external clock [s] (default %(default)g)")
    p.add_argument("--start-paused", action="store_true", help="wait for ~/resume or ~/step before publishing")
    p.add_argument("--subscribers", type=number(int, min=0), default=1, metavar="N",
                   help="wait until every played topic has N subscribers (default %(default)s; 0: do not wait)")
    p.add_argument("--match-timeout", type=POSITIVE, default=30.0, metavar="S",
                   help="fail if the subscribers are not there after S seconds (default %(default)g)")
    p.add_argument("--max-rate", type=NON_NEGATIVE, default=2000.0, metavar="MSG_S",
                   help="never publish more messages per second than this (default %(default)g, below what one "
                        "Python subscriber takes; 0: no limit)")
    p.add_argument("--domain-id", type=option(domain_id), default=None, metavar="D",
                   help="ROS_DOMAIN_ID, 0..232 (discovery then localhost only unless ROS_AUTOMATIC_DISCOVERY_RANGE "
                        "says otherwise); default: the environment's")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    add_live_option(p, "every message it publishes", "; put it after FILE, or give it a value")
    p.set_defaults(func=main, takes_ros_args=True)


def main(args):
    from suspension_ros import topics as T
    from suspension_ros.live_view import LiveViewError
    from suspension_ros.nodes.player import MatchTimeout, play
    from suspension_ros.playback import ReplayError, Selection, load_playlist, parse_remap
    try:
        if args.domain_id is None:
            environment_domain_id()  # the node would meet a bad ROS_DOMAIN_ID as a traceback
        selection = Selection(args.topics, args.exclude, dict(parse_remap(r) for r in args.remap),
                              args.start_offset, args.duration, args.time_base)
        playlist = load_playlist(args.file, selection)
        played = [name for name, *_ in playlist.topics]
        if args.clock and T.CLOCK in played:
            raise ReplayError(f"the bag's own {T.CLOCK} is played as recorded; --clock generates one only "
                              f"without it (add --exclude {T.CLOCK})")
        if args.follow_clock and T.CLOCK in played:
            raise ReplayError(f"--follow-clock listens to {T.CLOCK}, which this replay would also publish "
                              f"(add --exclude {T.CLOCK})")
    except (ReplayError, ValueError, LookupError) as exc:
        print(f"suspension-sil replay: {exc}", file=sys.stderr)
        return BAD_INPUT
    if args.domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
        own_participant_discovery()
    echo = None if args.json else (lambda m: print(m, file=sys.stderr, flush=True))
    try:
        report = play(playlist, {"rate": args.rate, "max_rate": args.max_rate, "loop": args.loop,
                                 "paused": args.start_paused, "follow": args.follow_clock,
                                 "lookahead": args.lookahead},
                      args.ros_args, subscribers=args.subscribers, match_timeout=args.match_timeout,
                      clock_hz=args.clock, echo=echo, live=args.live)
    except (ReplayError, LiveViewError) as exc:
        print(f"suspension-sil replay: {exc}", file=sys.stderr)
        return BAD_INPUT
    except MatchTimeout as exc:
        print(f"suspension-sil replay: {exc}", file=sys.stderr)
        return FAILED
    print_result(args, report, summary)
    return INTERRUPTED if report["interrupted"] else OK


def summary(report):
    lines = [f"published {report['messages']} of {report['planned']} messages"
             + (f" x {report['loops'] + 1} loops" if report["loops"] else "")
             + f" in {report['wall_time_s']:.2f} s ({report['time_base']} time base, {report['span_s']:.3f} s of "
             f"bag time, latest message {1e3 * report['max_lag_s']:.1f} ms late)"
             + (" - INTERRUPTED" if report["interrupted"] else "")]
    lines += [f"  {topic}: {count}" for topic, count in sorted(report["published"].items())]
    if "live_view" in report:
        from suspension_ros.live_view import summary_text
        lines.append(summary_text(report["live_view"]))
    return "\n".join(lines)
