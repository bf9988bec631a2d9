"""Controller presets and vehicle models from YAML, strictly.

Everything that can be wrong in a file stops with one line naming the file, the key, the value and what is
allowed (:class:`usv_mav.common.errors.ConfigError`). Names are looked up in the bundled configs (or in
``$USV_CONFIG_DIR``, see :mod:`usv_mav.common.configfiles`); a name that is an existing file path is loaded
from there instead.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Mapping

from ..common.configfiles import load_yaml, mapping, resolve
from ..common.errors import ConfigError
from ..common.params import ParamSet, ParamTable
from ..control import CONTROLLERS, Controller
from .hull import vehicle_file
from .scaling import ABSOLUTE, RELATIVE, TunedOn, plant_of, scale_params
from .vehicle_model import VEHICLE_PARAMS

PRESET_KEYS = ("description", "kind", "params", "per_scenario", "tuning", "scaling")
# The hull every bundled preset's numbers were designed and tuned on (usv_mav.autopilot.scaling).
DEFAULT_DESIGN_HULL = "lanxin"

# The preset whose values fill a controller kind's table when the configured preset is of another kind.
DEFAULT_PRESET_OF_KIND = {"vbac": "vbac", "pid": "pid-tuned", "adrc": "adrc", "cascade": "cascade"}


def load_vehicle(name_or_path: str | os.PathLike = "lanxin") -> ParamSet:
    """A vehicle model (configs/vehicles/NAME.yaml or a path): the Norrbin constants of eq. (1) (the file's
    ``source``, ``hull`` and ``identified`` blocks are read by :mod:`usv_mav.autopilot.hull`)."""
    src, data = vehicle_file(name_or_path)
    return VEHICLE_PARAMS.parse({k: v for k, v in data.items() if k in VEHICLE_PARAMS.by_key}, src)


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
    design: object = ABSOLUTE  # where the numbers are right: a vehicle model, a TunedOn, RELATIVE or ABSOLUTE

    def build(self, vehicle: ParamSet) -> Controller:
        return self.cls(self.params, vehicle)

    def params_for(self, vehicle: ParamSet | None) -> ParamSet:
        """The parameters scaled to ``vehicle``'s model (usv_mav.autopilot.scaling); None: as written."""
        if vehicle is None:
            return self.params
        return scale_params(self.params, self.kind, self.design, vehicle, self.source)


def _design(data: dict, src: str):
    spec = data.get("scaling", {"hull": DEFAULT_DESIGN_HULL})
    if spec in (RELATIVE, ABSOLUTE):
        return spec
    if isinstance(spec, dict) and set(spec) in ({"hull"}, {"hull", "plant_delta"}) and isinstance(spec["hull"], str):
        told = load_vehicle(spec["hull"])
        if "plant_delta" not in spec:
            return told
        d = spec["plant_delta"]
        if isinstance(d, bool) or not isinstance(d, (int, float)) or not -0.9 <= d <= 9.0:
            raise ConfigError(f"{src}: scaling.plant_delta = {d!r}: expected a number in [-0.9, 9] (the modelling "
                              f"error Delta of the scenario the preset was tuned in)")
        return TunedOn(told, plant_of(told, float(d), spec["hull"]))
    raise ConfigError(f"{src}: scaling = {spec!r}: expected {{hull: VEHICLE}} (the numbers are right for that "
                      f"hull), {{hull: VEHICLE, plant_delta: DELTA}} (tuned on that hull with Delta folded in, "
                      f"told VEHICLE), {RELATIVE} or {ABSOLUTE}")


def load_preset(name_or_path: str | os.PathLike = "vbac", scenario: str | None = None) -> Preset:
    """Load a controller preset (configs/controllers) or a bundled reference (configs/references: published
    constants kept as a yardstick, not offered for a boat); ``per_scenario`` overrides for ``scenario`` are
    applied on top."""
    path = resolve("controllers", name_or_path, also=("references",))
    src = str(path)
    data = mapping(load_yaml(path), src, PRESET_KEYS)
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
    return Preset(path.stem, kind, cls, params, str(data.get("description", "")), src, dict(per),
                  _design(data, src))


def controller_paramsets(preset: Preset, gains_scenario: str | None, fallback: Preset | None = None,
                         vehicle: ParamSet | None = None) -> list[ParamSet]:
    """One parameter set per controller kind, in kind order: the configured preset's for its kind, the
    fallback preset's for its kind, the bundled default preset's (or the declared defaults) for the others;
    each scaled to ``vehicle``'s model (None: as written)."""
    out = []
    for kind in CONTROLLERS.names():
        cls = CONTROLLERS.get(kind)
        if kind == preset.kind:
            out.append(preset.params_for(vehicle))
        elif fallback is not None and kind == fallback.kind:
            out.append(fallback.params_for(vehicle))
        else:
            name = DEFAULT_PRESET_OF_KIND.get(kind)
            ps = None
            if name is not None:
                try:
                    p = load_preset(name, gains_scenario)
                    ps = p.params_for(vehicle) if p.kind == kind else None
                except ConfigError:
                    ps = None
            if ps is None:
                ps = cls.TABLE.parse({}, f"<{kind} defaults>")
                ps = ps if vehicle is None else scale_params(ps, kind, load_vehicle(DEFAULT_DESIGN_HULL), vehicle)
            out.append(ps)
    return out
