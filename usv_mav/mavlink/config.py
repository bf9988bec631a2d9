"""The configuration of the autopilot service: defaults, then the YAML file, then the persisted parameter
file, then the command line. Every bad value stops with one line naming the file, the key, the value and what
is allowed."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..autopilot.core import build_store
from ..autopilot.mission import EMPTY, Plan, load_items
from ..autopilot.param_store import ParamStore
from ..autopilot.presets import Preset, load_preset, load_vehicle
from ..autopilot.tables import SERVICE_TABLES, ServoMap, parse_set
from ..autopilot.vehicle_model import VEHICLE_PARAMS
from ..common.configfiles import configs_dir, load_yaml
from ..common.errors import ConfigError, UsageError
from ..common.netaddr import parse_url
from ..common.params import ParamSet
from ..common.scheduling import REALTIME_PRIORITY_MAX, REALTIME_PRIORITY_MIN
from ..autopilot import jit
from .gcs.link import signing_state_default
from .plan import ItemRefused, decode_plan, load_plan_file
from .signing import load_key

CONFIG_KEYS = ("description", "vehicle", "controller", "gains_scenario", "vehicle_model", "params_file",
               "fallback_controller", "link", "actuator", "servo", "autopilot", "failsafe",
               "gcs_url", "gcs_key_file", "gcs_sign_state_file", "gcs", "manoeuvre", "mission_file", "mission",
               "guidance", "turn", "damper", "compiled_kernels", "realtime_priority")
COMPILED_KERNELS = ("auto", "on", "off")
DEFAULT_VEHICLE_URL = "udpin:127.0.0.1:14551"
DEFAULT_GCS_URL = "udpout:127.0.0.1:14550"  # where QGroundControl and MAVProxy listen


@dataclass
class ServiceConfig:
    vehicle_url: str
    preset: Preset
    store: ParamStore
    source: str
    fallback: Preset | None = None  # the controller that takes over from an insane one
    gcs_url: str | None = None  # the ground-station link (None: none)
    gcs_key: bytes | None = None  # MAVLink 2 signing key of the GCS link (None: signing off)
    gcs_sign_state: Path | None = None  # where the signing timestamp persists
    mission_file: Path | None = None  # where the plan uploaded by a ground station persists
    plan: Plan = EMPTY  # the plan at start (the mission file's, or --mission's)
    compiled_kernels: str = "off"  # the controllers' kernels as machine code: auto, on (numba required) or off
    realtime_priority: int = 0  # SCHED_FIFO priority of the daemon, 1..99 (0: the ordinary scheduler)
    vehicle_model: ParamSet | None = None  # the model the presets were scaled to at start


def default_config_path() -> Path:
    return configs_dir() / "autopilot.yaml"


def _str_or_none(data: dict, key: str, src: str, default: str | None) -> str | None:
    v = data.get(key, default)
    if v is not None and not isinstance(v, str):
        raise ConfigError(f"{src}: {key} = {v!r}: expected a string")
    return v


def load_service_config(path: Path | None, *, vehicle: str | None = None, controller: str | None = None,
                        gains_scenario: str | None = None, vehicle_model: str | None = None,
                        params_file: str | None = None, sets: list[str] = (), gcs_url: str | None = None,
                        gcs_key_file: str | None = None, gcs_sign_state_file: str | None = None,
                        mission: str | None = None, mission_file: str | None = None,
                        compiled_kernels: str | None = None, realtime_priority: int | None = None) -> ServiceConfig:
    """Defaults, then the YAML file, then the persisted parameter file, then the command line."""
    path = Path(path) if path is not None else default_config_path()
    src = str(path)
    data = load_yaml(path) or {}
    if not isinstance(data, dict):
        raise ConfigError(f"{src}: expected a mapping at the top level")
    for key in data:
        if key not in CONFIG_KEYS:
            raise ConfigError(f"{src}: unknown key {key!r}; allowed: {', '.join(CONFIG_KEYS)}")
    url = vehicle or _str_or_none(data, "vehicle", src, DEFAULT_VEHICLE_URL)
    preset_name = controller or _str_or_none(data, "controller", src, "vbac")
    gains = gains_scenario if gains_scenario is not None else _str_or_none(data, "gains_scenario", src, None)
    preset = load_preset(preset_name, gains or None)
    vm = vehicle_model if vehicle_model is not None else data.get("vehicle_model", "lanxin")
    if isinstance(vm, dict):
        vparams = VEHICLE_PARAMS.parse({k: v for k, v in vm.items() if k != "description"},
                                       f"{src}: vehicle_model")
    elif isinstance(vm, str):
        vparams = load_vehicle(vm)
    else:
        raise ConfigError(f"{src}: vehicle_model = {vm!r}: expected a vehicle name, a YAML path or a mapping")
    pfile = params_file if params_file is not None else _str_or_none(data, "params_file", src, None)
    sets_by = parse_set(list(sets), {t.name: t for t in SERVICE_TABLES})
    sets_ = [t.parse(data.get(t.name), f"{src}: {t.name}") for t in SERVICE_TABLES]
    ServoMap(sets_[2], f"{src}: servo")
    fb_name = _str_or_none(data, "fallback_controller", src, "pid-tuned")
    fallback = load_preset(fb_name, gains or None) if fb_name else None
    store = build_store(preset, vparams, gains_scenario=gains or None, fallback=fallback, service_sets=sets_,
                        path=Path(pfile) if pfile else None)
    store.load()
    for t in SERVICE_TABLES:  # the command line last, not persisted
        for key, value in sets_by[t.name].items():
            p = t.by_key[key]
            store.set_edge(p.mav, p.check(value, "--set"), persist=False)
    ServoMap(store.paramset("servo"), "servo")
    parse_url(url, "--vehicle" if vehicle else f"{src}: vehicle")
    gurl = gcs_url if gcs_url is not None else _str_or_none(data, "gcs_url", src, DEFAULT_GCS_URL)
    gurl = None if gurl in (None, "", "none") else gurl
    if gurl is not None:
        what = "--gcs" if gcs_url is not None else f"{src}: gcs_url"
        kind = parse_url(gurl, what)[0]
        if kind not in ("udpin", "udpout"):
            raise UsageError(f"{what} = {gurl!r}: expected udpout:HOST:PORT (send to a ground station, default "
                             f"{DEFAULT_GCS_URL}) or udpin:HOST:PORT (listen for ground stations)")
    kfile = gcs_key_file if gcs_key_file is not None else _str_or_none(data, "gcs_key_file", src, None)
    key = None
    if kfile and gurl is not None:  # no ground-station link (--no-gcs): the signing key is not needed, nor read
        if gcs_key_file is not None:
            key = load_key(kfile, "--gcs-key-file")
        else:
            try:
                key = load_key(kfile, f"{src}: gcs_key_file")
            except UsageError as exc:
                raise UsageError(f"{exc} (create it as docs/ground-station.md shows, pass --gcs-key-file FILE, or "
                                 f"start without a ground-station link: --no-gcs)") from None
    sfile = (gcs_sign_state_file if gcs_sign_state_file is not None
             else _str_or_none(data, "gcs_sign_state_file", src, None))
    sstate = Path(sfile) if sfile else signing_state_default(pfile)
    mfile = mission_file if mission_file is not None else _str_or_none(data, "mission_file", src, None)
    mpath = Path(mfile) if mfile else (Path(pfile).with_name("mission.json") if pfile else None)
    plan = EMPTY
    if mission:  # a plan file given at start replaces the persisted plan (and is persisted)
        plan = decode_plan(load_plan_file(mission).items)
    elif mpath is not None:
        items = load_items(mpath)
        if items is not None:
            try:
                plan = decode_plan(items)
            except ItemRefused as exc:
                raise ConfigError(f"{mpath}: {exc.text}") from None
    return ServiceConfig(url, preset, store, src, fallback, gurl, key, sstate, mpath, plan,
                         _compiled_kernels(data, src, compiled_kernels),
                         _realtime_priority(data, src, realtime_priority), vparams)


def _realtime_priority(data: dict, src: str, given: int | None) -> int:
    """realtime_priority (config) or --realtime-priority: the daemon's SCHED_FIFO priority, 1..99, or 0 / null
    for the ordinary scheduler (the default; usv_mav.common.scheduling)."""
    what, v = ("--realtime-priority", given) if given is not None else (f"{src}: realtime_priority",
                                                                          data.get("realtime_priority"))
    if v is None:
        return 0
    in_range = isinstance(v, int) and (v == 0 or REALTIME_PRIORITY_MIN <= v <= REALTIME_PRIORITY_MAX)
    if isinstance(v, bool) or not in_range:
        raise ConfigError(f"{what} = {v!r}: expected an integer SCHED_FIFO priority {REALTIME_PRIORITY_MIN}.."
                          f"{REALTIME_PRIORITY_MAX} (ArduPilot's main loop runs at 12), or 0 for the ordinary "
                          f"scheduler")
    return v


def _compiled_kernels(data: dict, src: str, given: str | None) -> str:
    """compiled_kernels (config) or --compiled-kernels: auto (machine code when numba is installed), on (numba
    required) or off (plain Python, the default). YAML reads a bare on / off / true / false as a boolean."""
    what, v = ("--compiled-kernels", given) if given is not None else (f"{src}: compiled_kernels",
                                                                       data.get("compiled_kernels", "off"))
    if v is True or v is False:
        v = "on" if v else "off"
    if v not in COMPILED_KERNELS:
        raise ConfigError(f"{what} = {v!r}: expected one of {', '.join(COMPILED_KERNELS)}")
    if v == "on":
        if not jit.available():
            raise ConfigError(f"{what} = on: numba is not installed (pip install 'usv-autopilot[fast]'), or "
                              f"USV_NO_JIT is set; use auto to fall back to plain Python")
    return v
