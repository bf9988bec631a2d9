"""``usv-autopilot``: the autopilot daemon's command line (see :mod:`usv_mav.mavlink.service`)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..autopilot.mission import save_items
from ..autopilot.scaling import GEAR_LAG_SHARE_MAX, gear_paced
from ..common.cli import OneLineParser, run_main
from ..common.fileio import check_writable, write_json, write_problem
from ..common.scheduling import GcPauses, realtime_scheduling
from ..common.units import rad_to_deg
from ..mavlink.actuators import ACTUATORS
from ..mavlink.config import DEFAULT_GCS_URL, load_service_config
from ..mavlink.service import PROG, Service


def build_parser() -> OneLineParser:
    p = OneLineParser(prog=PROG, description="Course-keeping autopilot: a MAVLink service around the control core.")
    p.add_argument("--vehicle", default=None, metavar="URL",
                   help="pymavlink URL of the flight controller: udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, "
                        "/dev/ttyACM0,115200 (default: the config's, udpin:127.0.0.1:14551)")
    p.add_argument("--config", type=Path, default=None, help="service YAML (default: configs/autopilot.yaml)")
    p.add_argument("--controller", default=None, help="controller preset name or YAML path (default: the config's)")
    p.add_argument("--gains-scenario", default=None,
                   help="use the preset's per_scenario gains of this scenario (default: the config's, none)")
    p.add_argument("--vehicle-model", default=None, help="vehicle model name or YAML path the controller is told")
    p.add_argument("--actuator", choices=tuple(ACTUATORS), default=None, help="rudder command path")
    p.add_argument("--target-deg", type=float, default=None, help="target course [deg] in AUTO")
    p.add_argument("--params-file", default=None, help="persist live parameter changes here")
    p.add_argument("--mission", default=None, metavar="FILE",
                   help="start with this plan (.plan from QGroundControl, .waypoints from MAVProxy, or a mission "
                        ".json); it replaces the persisted one (docs/missions.md)")
    p.add_argument("--mission-file", default=None, metavar="FILE",
                   help="persist the plan uploaded by a ground station here (default: the config's mission_file, "
                        "else mission.json beside the params file)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a service parameter, e.g. --set servo.channel=3 --set sysid=1")
    p.add_argument("--compiled-kernels", choices=("auto", "on", "off"), default=None,
                   help="run the control laws as machine code (numba, the 'fast' extra; compiled at start, cached "
                        "per machine): auto when numba is installed, on (required), off (default: the config's "
                        "compiled_kernels, off)")
    p.add_argument("--realtime-priority", type=int, default=None, metavar="N",
                   help="run under SCHED_FIFO at priority N (1..99; 0: the ordinary scheduler) with memory locked, "
                        "as ArduPilot's Linux main loop does (12); needs root or CAP_SYS_NICE (docs/on-a-boat.md)")
    p.add_argument("--tlog", type=Path, default=None, help="write the vehicle link's MAVLink traffic here (.tlog)")
    p.add_argument("--trace", type=Path, default=None, help="write one CSV row per command (time, rudder, signals)")
    p.add_argument("--stats", type=Path, default=None, help="write a JSON summary here at exit")
    p.add_argument("--exit-on-stdin-eof", action="store_true", help="stop when standard input closes")
    g = p.add_argument_group("ground station (docs/ground-station.md)")
    gcs = g.add_mutually_exclusive_group()
    gcs.add_argument("--gcs", default=None, metavar="URL",
                     help=f"ground-station link: udpout:HOST:PORT sends to a ground station, udpin:HOST:PORT listens "
                          f"(default: the config's gcs_url, {DEFAULT_GCS_URL})")
    gcs.add_argument("--no-gcs", action="store_true", help="no ground-station link")
    g.add_argument("--gcs-key-file", default=None, metavar="FILE",
                   help="MAVLink 2 signing on the GCS link: 32 raw bytes or a passphrase (as MAVProxy's "
                        "'signing key PASSPHRASE')")
    g.add_argument("--gcs-sign-state-file", default=None, metavar="FILE",
                   help="where the signing timestamp persists (default: signing-state.json beside the params file)")
    g.add_argument("--gcs-tlog", type=Path, default=None, help="write the GCS link's MAVLink traffic here (.tlog)")
    return p


def main(argv: list[str] | None = None) -> int:
    return run_main(PROG, lambda: _main(argv))


def _main(argv: list[str] | None) -> int:
    args = build_parser().parse_args(argv)
    for opt in ("stats", "tlog", "trace", "gcs_tlog"):  # found now, in one line, not after hours at sea
        if getattr(args, opt) is not None:
            check_writable(getattr(args, opt), "--" + opt.replace("_", "-"))
    sets = list(args.set)
    if args.actuator:
        sets.append(f"actuator.path={args.actuator}")
    if args.target_deg is not None:
        sets.append(f"autopilot.target_course_deg={args.target_deg!r}")
    cfg = load_service_config(args.config, vehicle=args.vehicle, controller=args.controller,
                              gains_scenario=args.gains_scenario, vehicle_model=args.vehicle_model,
                              params_file=args.params_file, sets=sets,
                              gcs_url="none" if args.no_gcs else args.gcs, gcs_key_file=args.gcs_key_file,
                              gcs_sign_state_file=args.gcs_sign_state_file, mission=args.mission,
                              mission_file=args.mission_file, compiled_kernels=args.compiled_kernels,
                              realtime_priority=args.realtime_priority)
    if args.mission and cfg.mission_file is not None:
        save_items(cfg.mission_file, cfg.plan.items)  # the plan given at start is the persisted one from now on
    watch = (sys.stdin.fileno(),) if args.exit_on_stdin_eof else ()
    service = Service(cfg, args.tlog, args.trace, watch, args.gcs_tlog)
    service.install_signal_handlers()
    if cfg.store.path is not None and (why := write_problem(cfg.store.path)) is not None:
        print(f"{PROG}: warning: params_file = {str(cfg.store.path)!r}: {why}: parameter changes from a ground "
              f"station take effect but are NOT saved (docs/ground-station.md)", file=sys.stderr, flush=True)
    if cfg.vehicle_model is not None and (paced := gear_paced(cfg.vehicle_model)) is not None:
        print(f"{PROG}: note: vehicle_model.rudder_lag_s = {cfg.vehicle_model.rudder_lag_s:g} s is over "
              f"{GEAR_LAG_SHARE_MAX:g} x the hull's time scale ({paced[0]:.3g} s): the gains are scaled to the "
              f"steering gear's {paced[1]:.3g} s instead (docs/hulls.md)", file=sys.stderr, flush=True)
    sched = realtime_scheduling(cfg.realtime_priority)  # after the kernels compiled and the links opened
    for why in sched["refused"]:
        print(f"{PROG}: warning: realtime_priority = {cfg.realtime_priority}: {why}; running without it "
              f"(docs/on-a-boat.md)", file=sys.stderr, flush=True)
    ap = service.autopilot
    print(f"{PROG}: {cfg.preset.name} ({cfg.preset.kind}), {ap.mode}{' armed' if ap.armed else ''}, target "
          f"{rad_to_deg(ap.target_course_rad):g} deg, rudder by {service.actuator.name} on servo "
          f"{cfg.store.paramset('servo').channel}, vehicle {cfg.vehicle_url}, ground station "
          f"{cfg.gcs_url or 'none'}{' (signed)' if cfg.gcs_key else ''}, mission of {len(cfg.plan)} items"
          f"{', SCHED_FIFO ' + str(sched['priority']) if sched['policy'] == 'fifo' else ''}"
          f"{', memory locked' if sched['memory_locked'] else ''}",
          file=sys.stderr, flush=True)
    pauses = GcPauses()  # last thing before the loop: what start-up built is never scanned again
    try:
        service.run()
    except KeyboardInterrupt:
        pass
    finally:
        service.shutdown()
        if args.stats is not None:
            write_json(args.stats, {**service.stats(), "scheduling": sched, "gc": pauses.stats()})
        pauses.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
