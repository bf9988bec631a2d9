"""Strict loading of the bundled (or user) YAML: vehicles, controller presets, scenarios.

Everything that can be wrong in a file stops with one line naming the file, the key, the value and what is
allowed (:class:`usv_mav.errors.ConfigError`). Names are looked up in ``configs/`` next to the package (or
in ``$USV_CONFIG_DIR``); a name that is an existing file path is loaded from there instead.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import yaml

from .control import CONTROLLERS, Controller
from .errors import ConfigError
from .params import Param, ParamSet, ParamTable, deg

REPO_CONFIGS = Path(__file__).resolve().parent.parent / "configs"

RUN_PARAMS = ParamTable("run", [
    Param("duration_s", "RUN_DURATION", 100.0, 0.0, 86400.0, "s",
          "Length of the run (Section 5: 100 s); 0 = until stopped (MAVLink SITL only)."),
    deg("initial_course_deg", "RUN_CRS0", 0.0, -360.0, 360.0, "deg", "Course at t = 0 (Section 5: 0)."),
    deg("target_course_deg", "RUN_TARGET", 10.0, -360.0, 360.0, "deg", "Target course (Section 5: 10)."),
    Param("control_rate_hz", "RUN_RATE", 50.0, 1.0, 1000.0, "Hz",
          "Rate at which the autopilot gets ATTITUDE and answers with a rudder command."),
    Param("seed", "RUN_SEED", 0, 0, 2**31 - 1, "-", "Seed of every random number in the run.", kind="int"),
], doc="How a scenario is run.")

SCENARIO_KEYS = ("description", "vehicle", "run", "plant", "disturbance")
PRESET_KEYS = ("description", "kind", "params", "per_scenario", "tuning")


def configs_dir() -> Path:
    env = os.environ.get("USV_CONFIG_DIR")
    return Path(env) if env else REPO_CONFIGS


def load_yaml(path: Path) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or "invalid YAML"
        raise ConfigError(f"{path}:{where}: {problem}") from None


def available(kind: str) -> list[str]:
    d = configs_dir() / kind
    return sorted(p.stem for p in d.glob("*.yaml")) if d.is_dir() else []


def resolve(kind: str, name_or_path: str | os.PathLike) -> Path:
    """configs/<kind>/<name>.yaml, or the given path if it is a file."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") and p.is_file():
        return p
    cand = configs_dir() / kind / f"{name_or_path}.yaml"
    if cand.is_file():
        return cand
    singular = kind[:-1] if kind.endswith("s") else kind
    raise ConfigError(f"{singular} = {str(name_or_path)!r}: no such file or bundled name; expected a .yaml "
                      f"path or one of {', '.join(available(kind)) or '(none)'}")


def _mapping(data: Any, source: str, allowed: tuple[str, ...]) -> dict:
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: expected a mapping at the top level, got {type(data).__name__}")
    for key in data:
        if key not in allowed:
            raise ConfigError(f"{source}: unknown key {key!r}; allowed: {', '.join(allowed)}")
    return dict(data)


def load_vehicle(name_or_path: str = "lanxin") -> ParamSet:
    from sim_vehicle.model import VEHICLE_PARAMS

    path = resolve("vehicles", name_or_path)
    data = _mapping(load_yaml(path), str(path), tuple(VEHICLE_PARAMS.by_key) + ("description",))
    data.pop("description", None)
    return VEHICLE_PARAMS.parse(data, str(path))


@dataclass
class Scenario:
    name: str
    description: str
    vehicle: ParamSet
    run: ParamSet
    plant: ParamSet
    disturbance_spec: dict
    source: str

    def make_disturbance(self):
        from sim_vehicle.disturbance import make_disturbance

        return make_disturbance(self.disturbance_spec, self.source)

    def with_overrides(self, **run_overrides: Any) -> "Scenario":
        return Scenario(self.name, self.description, self.vehicle, self.run.replace(self.source, **run_overrides),
                        self.plant, self.disturbance_spec, self.source)


def load_scenario(name_or_path: str = "weak") -> Scenario:
    from sim_vehicle.env import PLANT_PARAMS

    path = resolve("scenarios", name_or_path)
    src = str(path)
    data = _mapping(load_yaml(path), src, SCENARIO_KEYS)
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ConfigError(f"{src}: description = {description!r}: expected a string")
    vehicle_name = data.get("vehicle", "lanxin")
    if not isinstance(vehicle_name, str):
        raise ConfigError(f"{src}: vehicle = {vehicle_name!r}: expected a vehicle name or path")
    vehicle = load_vehicle(vehicle_name)
    run = RUN_PARAMS.parse(data.get("run"), f"{src}: run")
    plant = PLANT_PARAMS.parse(data.get("plant"), f"{src}: plant")
    dist = data.get("disturbance", {"kind": "none"})
    scen = Scenario(path.stem, description, vehicle, run, plant, dist, src)
    scen.make_disturbance()  # validate now, not in the middle of a run
    return scen


@dataclass
class Preset:
    """A named controller configuration: a controller kind and its parameter values."""

    name: str
    kind: str
    cls: type[Controller]
    params: ParamSet
    description: str = ""
    source: str = ""
    per_scenario: dict = field(default_factory=dict)

    def build(self, vehicle: ParamSet) -> Controller:
        return self.cls(self.params, vehicle)


def load_preset(name_or_path: str = "vbac", scenario: str | None = None) -> Preset:
    """Load a controller preset; ``per_scenario`` overrides for ``scenario`` are applied on top."""
    path = resolve("controllers", name_or_path)
    src = str(path)
    data = _mapping(load_yaml(path), src, PRESET_KEYS)
    kind = data.get("kind")
    cls = CONTROLLERS.get(kind, f"{src}: kind")
    table: ParamTable = cls.TABLE
    params = table.parse(data.get("params"), f"{src}: params")
    per = data.get("per_scenario") or {}
    if not isinstance(per, Mapping):
        raise ConfigError(f"{src}: per_scenario = {per!r}: expected a mapping of scenario name to parameters")
    for scen_name, over in per.items():  # validate every override now
        table.parse(over, f"{src}: per_scenario.{scen_name}", base=params.edge)
    if scenario is not None and scenario in per:
        params = table.parse(per[scenario], f"{src}: per_scenario.{scenario}", base=params.edge)
    return Preset(path.stem, kind, cls, params, str(data.get("description", "")), src, dict(per))


def all_tables() -> list[ParamTable]:
    """Every declared parameter table (for docs/parameters.md)."""
    from sim_vehicle.disturbance import DISTURBANCES
    from sim_vehicle.env import PLANT_PARAMS
    from sim_vehicle.model import VEHICLE_PARAMS

    tables = [VEHICLE_PARAMS, RUN_PARAMS, PLANT_PARAMS]
    tables += [DISTURBANCES.get(n).TABLE for n in DISTURBANCES.names()]
    tables += [CONTROLLERS.get(n).TABLE for n in CONTROLLERS.names()]
    from sim_vehicle.mavlink_vehicle import SIM_VEHICLE_PARAMS

    from .gcs_params import CONTROL_PARAMS
    from .link_faults import TABLE as LINK_FAULT_PARAMS
    from .service_params import SERVICE_TABLES

    tables += list(SERVICE_TABLES) + [CONTROL_PARAMS, SIM_VEHICLE_PARAMS, LINK_FAULT_PARAMS]
    return tables
