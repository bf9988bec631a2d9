"""A scenario: the true hull, the plant (servo, sensors), the sea, how the boat moves (speed, current, home)
and how the run goes (seed, courses, duration, control rate). Loaded strictly from YAML
(configs/scenarios/NAME.yaml or a path)."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from typing import Any

from usv_mav.autopilot.hull import load_hull
from usv_mav.autopilot.manoeuvre import MANOEUVRE_PARAMS
from usv_mav.autopilot.presets import load_vehicle
from usv_mav.common.configfiles import load_yaml, mapping, resolve
from usv_mav.common.errors import ConfigError
from usv_mav.common.params import Param, ParamSet, ParamTable, deg

from .disturbance import make_disturbance
from .env import MOTION_PARAMS, PLANT_PARAMS

RUN_PARAMS = ParamTable("run", [
    Param("duration_s", "RUN_DURATION", 100.0, 0.0, 86400.0, "s",
          "Length of the run (Section 5: 100 s); 0 = until stopped (MAVLink SITL only)."),
    deg("initial_course_deg", "RUN_CRS0", 0.0, -360.0, 360.0, "deg", "Course at t = 0 (Section 5: 0)."),
    deg("target_course_deg", "RUN_TARGET", 10.0, -360.0, 360.0, "deg", "Target course (Section 5: 10)."),
    Param("control_rate_hz", "RUN_RATE", 50.0, 1.0, 1000.0, "Hz",
          "Rate at which the autopilot gets ATTITUDE and answers with a rudder command."),
    Param("seed", "RUN_SEED", 0, 0, 2**31 - 1, "-", "Seed of every random number in the run.", kind="int"),
], doc="How a scenario is run.")

SCENARIO_KEYS = ("description", "vehicle", "run", "plant", "disturbance", "manoeuvre", "steering_from_hull",
                 "motion", "gains")


@dataclass
class Scenario:
    name: str
    description: str
    vehicle: ParamSet
    run: ParamSet
    plant: ParamSet
    disturbance_spec: dict
    source: str
    # The hull the autopilot is told (its nominal model); None: the true hull. A campaign varies the true hull
    # and keeps the nominal one, as on a real boat whose K and T are only roughly known.
    nominal_vehicle: ParamSet | None = None
    manoeuvre: ParamSet | None = None  # a commissioning manoeuvre (mode MANOEUVRE) instead of a course step
    hull: ParamSet | None = None       # the vehicle file's hull block (length, test speed, steering gear)
    motion: ParamSet = field(default_factory=lambda: MOTION_PARAMS.parse({}, "<defaults>"))  # speed, current, home
    gains: str | None = None  # whose per_scenario gains a tuned preset runs with here (None: this scenario's)
    vehicle_name: str | None = None  # the vehicle file the hull came from (a tuned preset states it)

    @property
    def gains_scenario(self) -> str:
        return self.gains or self.name

    def controller_vehicle(self) -> ParamSet:
        """The boat the controller is told: ``nominal_vehicle`` when set (a campaign's base boat, servo
        included), else the true hull with the plant's servo (rate limit and lag) as a datasheet would give
        it. The modelling error Delta, the sensors and the sea stay unknown to it."""
        if self.nominal_vehicle is not None:
            return self.nominal_vehicle
        return self.vehicle.replace(self.source, rudder_rate_max_deg_s=self.plant.edge["rudder_rate_max_deg_s"],
                                    rudder_lag_s=self.plant.rudder_lag_s)

    def make_disturbance(self):
        return make_disturbance(self.disturbance_spec, self.source)

    def with_overrides(self, **run_overrides: Any) -> "Scenario":
        return Scenario(self.name, self.description, self.vehicle, self.run.replace(self.source, **run_overrides),
                        self.plant, self.disturbance_spec, self.source, nominal_vehicle=self.nominal_vehicle,
                        manoeuvre=self.manoeuvre, hull=self.hull, motion=self.motion, gains=self.gains,
                        vehicle_name=self.vehicle_name)

    def with_motion(self, source: str = "<override>", **motion_overrides: Any) -> "Scenario":
        """The same scenario with some motion parameters (edge units) replaced."""
        return dataclasses.replace(self, motion=self.motion.replace(source, **motion_overrides))


def load_scenario(name_or_path: str | os.PathLike = "weak") -> Scenario:
    path = resolve("scenarios", name_or_path)
    src = str(path)
    data = mapping(load_yaml(path), src, SCENARIO_KEYS)
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ConfigError(f"{src}: description = {description!r}: expected a string")
    vehicle_name = data.get("vehicle", "lanxin")
    if not isinstance(vehicle_name, str):
        raise ConfigError(f"{src}: vehicle = {vehicle_name!r}: expected a vehicle name or path")
    vehicle = load_vehicle(vehicle_name)
    hull = load_hull(vehicle_name)
    run = RUN_PARAMS.parse(data.get("run"), f"{src}: run")
    plant_edge = dict(data.get("plant") or {}) if isinstance(data.get("plant"), dict) else data.get("plant")
    steering = data.get("steering_from_hull", False)
    if not isinstance(steering, bool):
        raise ConfigError(f"{src}: steering_from_hull = {steering!r}: expected true or false")
    if steering and isinstance(plant_edge, dict):  # the published steering gear, unless the plant says otherwise
        plant_edge.setdefault("rudder_rate_max_deg_s", hull.edge["rudder_rate_max_deg_s"])
        plant_edge.setdefault("rudder_lag_s", hull.edge["rudder_lag_s"])
    plant = PLANT_PARAMS.parse(plant_edge, f"{src}: plant")
    dist = data.get("disturbance", {"kind": "none"})
    mnv = data.get("manoeuvre")
    mnv = MANOEUVRE_PARAMS.parse(mnv, f"{src}: manoeuvre") if mnv is not None else None
    motion = MOTION_PARAMS.parse(data.get("motion"), f"{src}: motion")
    gains = data.get("gains")
    if gains is not None and not isinstance(gains, str):
        raise ConfigError(f"{src}: gains = {gains!r}: expected the name of a scenario whose tuned gains to use")
    scen = Scenario(path.stem, description, vehicle, run, plant, dist, src, manoeuvre=mnv, hull=hull, motion=motion,
                    gains=gains, vehicle_name=vehicle_name)
    scen.make_disturbance()  # validate now, not in the middle of a run
    return scen
