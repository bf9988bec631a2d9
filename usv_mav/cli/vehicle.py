"""``sim-vehicle``: the simulated boat as a MAVLink 2 vehicle (see :mod:`sim_vehicle.mavlink_vehicle`)."""

from __future__ import annotations

import sys
from pathlib import Path

from sim_vehicle.mavlink_vehicle import PROG, MavlinkVehicle, Stopped, load_settings
from sim_vehicle.scenario import load_scenario

from ..common.cli import OneLineParser, run_main
from ..common.fileio import write_json
from ..common.scheduling import batch_scheduling


def build_parser() -> OneLineParser:
    p = OneLineParser(prog=PROG, description="The simulated boat as a MAVLink 2 vehicle (a flight controller on a "
                                       "rudder-steered boat).")
    p.add_argument("--scenario", default="weak", help="scenario name or YAML path: plant, disturbance, seed, "
                   "initial course, duration and control rate (default: weak)")
    p.add_argument("--out", action="append", default=None, metavar="URL",
                   help="pymavlink URL to talk on; repeat for several (default: udpout:127.0.0.1:14551)")
    clock = p.add_mutually_exclusive_group()
    clock.add_argument("--realtime", dest="clock", action="store_const", const="realtime",
                       help="pace by the wall clock (the default unless the config says otherwise)")
    clock.add_argument("--lockstep", dest="clock", action="store_const", const="lockstep",
                       help="advance one period per answered ATTITUDE (deterministic, fast)")
    p.add_argument("--duration", type=float, default=None, help="vehicle seconds to run; 0 = until stopped "
                   "(default: the scenario's duration)")
    p.add_argument("--rate", type=float, default=None, help="ATTITUDE rate = control rate [Hz] (default: the "
                   "scenario's, 50)")
    p.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    p.add_argument("--config", type=Path, default=None, help="YAML with sim_vehicle: and servo: parameters")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override one parameter, e.g. --set servo_timeout_s=0.5 --set servo.channel=3")
    p.add_argument("--trace", type=Path, default=None, help="write one CSV row per control period here")
    p.add_argument("--stats", type=Path, default=None, help="write a JSON summary here at exit")
    p.add_argument("--progress", type=float, default=0.0, metavar="S",
                   help="print the time, course and rudder every S seconds of vehicle time (default: never)")
    p.add_argument("--exit-on-stdin-eof", action="store_true",
                   help="stop when standard input closes (for a parent process that may die)")
    return p


def main(argv: list[str] | None = None) -> int:
    return run_main(PROG, lambda: _main(argv))


def _main(argv: list[str] | None) -> int:
    args = build_parser().parse_args(argv)
    scenario = load_scenario(args.scenario)
    over = {}
    for key, value in (("duration_s", args.duration), ("control_rate_hz", args.rate), ("seed", args.seed)):
        if value is not None:
            over[key] = value
    if over:
        scenario = scenario.with_overrides(**over)
    sets = list(args.set)
    if args.clock:
        sets.append(f"clock={args.clock}")
    sim, servo = load_settings(args.config, sets)
    outs = args.out or ["udpout:127.0.0.1:14551"]
    watch = (sys.stdin.fileno(),) if args.exit_on_stdin_eof else ()
    vehicle = MavlinkVehicle(scenario, sim, servo, outs, args.trace, watch)
    vehicle.progress_s = max(0.0, args.progress)
    vehicle.install_signal_handlers()
    print(f"{PROG}: {scenario.name}, {sim.clock} at {vehicle.rate_hz:g} Hz, sysid {sim.sysid}/{sim.compid}, "
          f"rudder on servo {servo.channel}, talking on {', '.join(outs)}", file=sys.stderr, flush=True)
    batch = batch_scheduling()  # only once the input is good: a refused start leaves the caller's process as it was
    try:
        vehicle.run(scenario.run.duration_s)
    except (Stopped, KeyboardInterrupt):
        pass
    finally:
        if args.stats is not None:
            write_json(args.stats, {**vehicle.stats(), "batch_scheduling": batch})
        vehicle.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
