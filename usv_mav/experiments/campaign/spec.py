"""A campaign spec: base scenario(s), seeded variations, the controllers; loaded strictly from YAML.

    description: what the campaign is for
    role: train                 # train (tuning may read it), heldout (nothing tuned may), or other
    seed: 1                     # the condition stream: condition i draws from its own generator
    conditions: 200
    base: [realistic]           # one base scenario per condition, drawn uniformly from this list
    nominal: base               # the autopilot is told the base hull (true hull varied) | true: the true hull
    controllers: [pid-tuned, cascade-tuned, adrc-tuned, vbac-tuned, vbac-tuned@strong-realistic]
    reference: cascade          # the tuner's per-condition ITAE reference (usv-sitl tune --campaign)
    vary:                       # TABLE.KEY of the scenario (edge units, as in its YAML) or a special key
      run.seed: {int: [0, 1073741823]}
      course_change_deg: {uniform: [5, 90], signed: true}
      vehicle.K_per_s: {scale: [0.5, 1.5]}
      plant.rudder_lag_s: {uniform: [0.05, 0.3]}
      run.control_rate_hz: {choice: [25, 50]}
      sea_scale: {uniform: [0, 3]}

A mission campaign (docs/missions.md) adds ``missions`` (plan files, or bundled plans by name: each condition
draws one) and optionally ``guidance`` (the laws to compare: each controller runs with each, as
``CONTROLLER+LAW``), and may vary the scenario's ``motion`` table (``motion.current_speed_m_s``,
``motion.current_dir_deg``, ``motion.surge_speed_m_s``, ...). Its pairs run the plan in AUTO
(usv_mav.experiments.missions.run_mission_inprocess) and score by the RMS cross-track error.

Distributions: ``uniform: [lo, hi]``, ``loguniform: [lo, hi]`` (lo > 0), ``int: [lo, hi]`` (inclusive),
``choice: [v, ...]``, ``scale: [lo, hi]`` (a uniform factor on the base scenario's value); ``signed: true``
gives a uniform draw a random sign. ``follows: {KEY: EXPONENT, ...}`` multiplies a uniform, loguniform or
numeric choice draw by each named vary key's drawn value to that power (edge units; the named keys are drawn
positive and follow nothing themselves): ``vehicle.K_per_s: {loguniform: [0.2, 0.8], follows: {vehicle.T_s:
-1}}`` draws K*T and gives K. The draws themselves (and so every spec without ``follows``) are unchanged.
Tables: ``vehicle`` (the true hull), ``plant`` (Delta, servo, sensors), ``run`` (seed, duration, ATTITUDE
rate, courses), ``disturbance`` (the base's disturbance kind). Special keys: ``course_change_deg`` (target =
initial course + change, up to +-180 deg) and ``sea_scale`` (multiplies every amplitude of the disturbance,
deg/s^2: with base ``realistic``, 0 is calm water and 3 is ``strong-realistic``'s sea). Every range is checked
against the parameter's declared range when the spec is loaded, and a bad spec stops with one line naming the
file, the key, the value and what is allowed.

Condition i of a spec draws its values, in sorted key order, from ``numpy.random.default_rng([seed, ROLE, i])``
(ROLE 0 train, 1 heldout, 2 other): a condition never depends on how many there are, and train and heldout
never share a stream. A ``train`` spec must draw ``run.seed`` from [0, 2^30) and a ``heldout`` one from
[2^30, 2^31): their noise and sea realisations are disjoint by construction, whatever their other values.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import dataclass, field

import numpy as np

from sim_vehicle.disturbance import DISTURBANCES
from sim_vehicle.env import MOTION_PARAMS, PLANT_PARAMS
from sim_vehicle.scenario import RUN_PARAMS, Scenario, load_scenario
from usv_mav.autopilot.tables import SERVICE_TABLES
from usv_mav.autopilot.vehicle_model import VEHICLE_PARAMS

from ...common.configfiles import load_yaml, mapping, resolve
from ...common.errors import ConfigError, UsageError
from ...guidance import GUIDANCE
from ...mavlink.plan import load_plan_file
from ..compare import load_spec
from ..missions import bundled_plan

SPEC_KEYS = ("description", "role", "seed", "conditions", "base", "nominal", "controllers", "reference", "vary",
             "missions", "guidance", "service")
# The autopilot-service tables a campaign may set for every run (as configs/autopilot-boat.yaml does on the boat):
# the course-change reference and the yaw damper.
SERVICE_KEYS = ("turn", "damper")
ROLES = ("train", "heldout", "other")
ROLE_STREAM = {"train": 0, "heldout": 1, "other": 2}
NOMINAL = ("base", "true")
DISTS = ("uniform", "loguniform", "int", "choice", "scale")
TABLES = {"vehicle": VEHICLE_PARAMS, "plant": PLANT_PARAMS, "run": RUN_PARAMS}
MISSION_TABLES = {**TABLES, "motion": MOTION_PARAMS}  # a mission campaign may vary the speed and the current
GUIDANCE_SEP = "+"  # a mission campaign's controller entry CONTROLLER+LAW: that preset with that guidance law
SPECIAL = {"course_change_deg": (-180.0, 180.0), "sea_scale": (0.0, 100.0)}
# run.seed ranges by role: disjoint, so no train condition shares a noise or sea realisation with a heldout one.
SEED_RANGES = {"train": (0, 2**30 - 1), "heldout": (2**30, 2**31 - 1)}
MAX_CONDITIONS = 1_000_000


@dataclass(frozen=True)
class Variation:
    key: str          # TABLE.KEY or a special key
    dist: str
    args: tuple       # (lo, hi) or the choices
    signed: bool = False
    follows: tuple = ()  # ((vary key, exponent), ...): the draw is multiplied by each key's value ** exponent

    def draw(self, rng: np.random.Generator, base_value=None):
        if self.dist == "choice":
            return self.args[int(rng.integers(len(self.args)))]
        if self.dist == "int":
            return int(rng.integers(self.args[0], self.args[1] + 1))
        lo, hi = self.args
        u = float(rng.random())
        if self.dist == "loguniform":
            x = math.exp(math.log(lo) + u * (math.log(hi) - math.log(lo)))
        else:
            x = lo + u * (hi - lo)
        if self.dist == "scale":
            return float(base_value) * x
        if self.signed and float(rng.random()) < 0.5:
            x = -x
        return x


@dataclass(frozen=True)
class Condition:
    """One drawn condition: its index, the base scenario's name and the drawn values (spec keys, edge units)."""

    index: int
    base: str
    values: dict = field(default_factory=dict)
    plan: str | None = None  # a mission campaign's plan file for this condition

    @property
    def id(self) -> str:
        return f"c{self.index:06d}"


@dataclass
class CampaignSpec:
    name: str
    source: str
    description: str
    role: str
    seed: int
    n_conditions: int
    bases: dict            # name -> Scenario
    base_names: list
    nominal: str
    controllers: list
    reference: str
    vary: list             # of Variation, sorted by key
    raw: dict              # the parsed YAML (its hash identifies the spec's results)
    missions: list = field(default_factory=list)  # plan file paths (a mission campaign), else empty
    service: dict = field(default_factory=dict)   # service tables for every run ({table: {key: value}})

    @property
    def tables(self) -> dict:
        """The scenario tables a vary key may name (and a row's parameter columns come from)."""
        return MISSION_TABLES if self.missions else TABLES

    def digest(self) -> str:
        """Identifies the rows this spec produces (a resumed run must be of the same spec; the description may
        change)."""
        text = json.dumps({k: v for k, v in self.raw.items() if k != "description"}, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def condition(self, i: int) -> Condition:
        rng = np.random.default_rng([self.seed, ROLE_STREAM[self.role], i])
        base = self.base_names[int(rng.integers(len(self.base_names)))] if len(self.base_names) > 1 \
            else self.base_names[0]
        plan = None
        if self.missions:  # drawn after the base and before the values: a course campaign's stream is unchanged
            plan = self.missions[int(rng.integers(len(self.missions)))] if len(self.missions) > 1 \
                else self.missions[0]
        scen = self.bases[base]
        values = {}
        for v in self.vary:
            values[v.key] = v.draw(rng, _base_value(scen, v.key) if v.dist == "scale" else None)
        drawn = dict(values)
        for v in self.vary:
            for k, e in v.follows:
                values[v.key] *= drawn[k] ** e
        return Condition(i, base, values, plan)

    def conditions(self, n: int | None = None) -> list[Condition]:
        return [self.condition(i) for i in range(self.n_conditions if n is None else n)]

    def scenario(self, cond: Condition) -> Scenario:
        """The condition as a scenario (named after its base, so tuned presets use the base's entries)."""
        base = self.bases[cond.base]
        src = f"{self.source}: {cond.id}"
        over: dict = {t: {} for t in (*MISSION_TABLES, "disturbance")}
        for key, value in cond.values.items():
            if key in SPECIAL:
                continue
            table, k = key.split(".", 1)
            over[table][k] = value
        run_over = over["run"]
        if "course_change_deg" in cond.values:
            initial = run_over.get("initial_course_deg", base.run.edge["initial_course_deg"])
            run_over["target_course_deg"] = initial + cond.values["course_change_deg"]
        dist = dict(base.disturbance_spec)
        dist.update(over["disturbance"])
        if "sea_scale" in cond.values:
            kind = dist.get("kind", "none")
            table = DISTURBANCES.get(kind).TABLE
            for k in amplitude_keys(kind):
                dist[k] = float(dist.get(k, table.by_key[k].default)) * cond.values["sea_scale"]
        vehicle = base.vehicle.replace(src, **over["vehicle"])
        scen = Scenario(base.name, base.description, vehicle, base.run.replace(src, **run_over),
                        base.plant.replace(src, **over["plant"]), dist, src,
                        nominal_vehicle=base.controller_vehicle() if self.nominal == "base" else None,
                        hull=base.hull, motion=base.motion.replace(src, **over["motion"]), gains=base.gains)
        scen.make_disturbance()
        return scen


def amplitude_keys(kind: str) -> list[str]:
    """The disturbance parameters that sea_scale multiplies: those in deg/s^2 (means, sigmas, amplitudes)."""
    return [p.key for p in DISTURBANCES.get(kind).TABLE.params if p.unit == "deg/s^2"]


def _base_value(scen: Scenario, key: str):
    table, k = key.split(".", 1)
    if table == "disturbance":
        kind = scen.disturbance_spec.get("kind", "none")
        return scen.disturbance_spec.get(k, DISTURBANCES.get(kind).TABLE.by_key[k].default)
    return {"vehicle": scen.vehicle, "plant": scen.plant, "run": scen.run, "motion": scen.motion}[table].edge[k]


def _param_of(key: str, bases: dict, where: str, tables: dict = TABLES):
    """The declared Param of a vary key (None for a special key); every base must have it."""
    if key in SPECIAL:
        return None
    if "." not in key:
        raise ConfigError(f"{where}: unknown key {key!r}; expected TABLE.KEY with TABLE one of "
                          f"{', '.join((*tables, 'disturbance'))}, or one of {', '.join(SPECIAL)}")
    table, k = key.split(".", 1)
    if table == "motion" and table not in tables:
        raise ConfigError(f"{where}: {key}: the motion table (speed, current) is varied in a mission campaign "
                          f"only; add missions: [PLAN, ...]")
    if table in tables:
        p = tables[table].by_key.get(k)
        if p is None:
            raise ConfigError(f"{where}: unknown key {k!r} for {table}; allowed: {', '.join(tables[table].by_key)}")
        return p
    if table == "disturbance":
        kinds = {s.disturbance_spec.get("kind", "none") for s in bases.values()}
        if len(kinds) != 1:
            raise ConfigError(f"{where}: the base scenarios have disturbance kinds {sorted(kinds)}; disturbance "
                              f"keys need one kind")
        kind = kinds.pop()
        tab = DISTURBANCES.get(kind).TABLE
        p = tab.by_key.get(k)
        if p is None:
            raise ConfigError(f"{where}: unknown key {k!r} for disturbance {kind}; allowed: "
                              f"{', '.join(tab.by_key) or '(none)'}")
        return p
    raise ConfigError(f"{where}: unknown table {table!r}; expected one of {', '.join((*tables, 'disturbance'))}")


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _variation(key: str, raw, bases: dict, src: str, tables: dict = TABLES) -> Variation:
    where = f"{src}: vary.{key}"
    if key in ("run.target_course_deg",):
        raise ConfigError(f"{where}: the target is set by course_change_deg (initial course + change)")
    param = _param_of(key, bases, f"{src}: vary", tables)
    if not isinstance(raw, dict):
        raise ConfigError(f"{where} = {raw!r}: expected a mapping with one of {', '.join(DISTS)}")
    dists = [d for d in raw if d in DISTS]
    extra = [d for d in raw if d not in DISTS and d not in ("signed", "follows")]
    if extra:
        raise ConfigError(f"{where}: unknown key {extra[0]!r}; allowed: {', '.join(DISTS)}, signed, follows")
    if len(dists) != 1:
        raise ConfigError(f"{where} = {raw!r}: expected exactly one of {', '.join(DISTS)}")
    dist = dists[0]
    args = raw[dist]
    signed = raw.get("signed", False)
    if not isinstance(signed, bool):
        raise ConfigError(f"{where}.signed = {signed!r}: expected true or false")
    if signed and dist not in ("uniform", "loguniform"):
        raise ConfigError(f"{where}.signed = true: only a uniform or loguniform draw can be signed")
    if dist == "choice":
        if not isinstance(args, list) or not args:
            raise ConfigError(f"{where}.choice = {args!r}: empty; expected a non-empty list of values")
        values = tuple(args)
    else:
        if not (isinstance(args, list) and len(args) == 2 and all(_number(a) for a in args)):
            raise ConfigError(f"{where}.{dist} = {args!r}: expected [min, max], two finite numbers")
        lo, hi = args
        if lo > hi:
            raise ConfigError(f"{where}.{dist} = {args!r}: min > max; expected [min, max] with min <= max")
        if dist == "int" and not (float(lo).is_integer() and float(hi).is_integer()):
            raise ConfigError(f"{where}.int = {args!r}: expected two integers")
        if dist == "loguniform" and lo <= 0:
            raise ConfigError(f"{where}.loguniform = {args!r}: expected 0 < min <= max")
        values = (int(lo), int(hi)) if dist == "int" else (float(lo), float(hi))
    follows = _follows(raw.get("follows"), dist, values, where)
    if param is not None and param.kind == "int" and dist in ("uniform", "loguniform", "scale"):
        raise ConfigError(f"{where}.{dist}: {key} is an integer; use int or choice")
    if follows:  # its range is checked once every key it follows is known (_check_follows)
        return Variation(key, dist, values, signed, follows)
    # Every value the draw can give must be allowed by the parameter's declaration (or the special range).
    if dist == "scale":
        if param is None:
            raise ConfigError(f"{where}.scale: {key} has no base value; use uniform")
        extremes = [v * _base_value(s, key) for s in bases.values() for v in values]
    elif dist == "choice":
        extremes = list(values)
    else:
        extremes = list(values) + ([-v for v in values] if signed else [])
    for x in extremes:
        if param is not None:
            param.check(x, f"{where}.{dist}")
        else:
            lo_s, hi_s = SPECIAL[key]
            if not (_number(x) and lo_s <= x <= hi_s):
                raise ConfigError(f"{where}.{dist} = {args!r}: {x!r} is outside {key}'s range "
                                  f"[{lo_s:g}, {hi_s:g}]")
    return Variation(key, dist, values, signed)


def _follows(raw, dist: str, values: tuple, where: str) -> tuple:
    if raw is None:
        return ()
    if not (isinstance(raw, dict) and raw and all(_number(e) for e in raw.values())):
        raise ConfigError(f"{where}.follows = {raw!r}: expected a mapping of vary keys to exponents (numbers)")
    if dist not in ("uniform", "loguniform", "choice") or not all(_number(x) for x in values):
        raise ConfigError(f"{where}.follows: only a uniform, loguniform or numeric choice draw can follow "
                          f"another key")
    return tuple((str(k), float(e)) for k, e in sorted(raw.items(), key=lambda kv: str(kv[0])))


def _extremes(v: Variation) -> list:
    if v.dist == "choice":
        return [min(v.args), max(v.args)] if all(_number(x) for x in v.args) else list(v.args)
    return list(v.args) + ([-x for x in v.args] if v.signed else [])


def _check_follows(vary: list, bases: dict, src: str, tables: dict = TABLES) -> None:
    """A key that follows others: they are drawn, positive, follow nothing; every value it can take is allowed."""
    by_key = {v.key: v for v in vary}
    for v in vary:
        if not v.follows:
            continue
        where = f"{src}: vary.{v.key}.follows"
        corners = _extremes(v)
        for k, e in v.follows:
            f = by_key.get(k)
            if f is None or f.follows or k == v.key:
                raise ConfigError(f"{where}: {k!r} is not a vary key that follows nothing; allowed: "
                                  f"{', '.join(w.key for w in vary if not w.follows) or '(none)'}")
            ext = ([x * _base_value(s, k) for s in bases.values() for x in f.args] if f.dist == "scale"
                   else _extremes(f))
            if not all(_number(x) and x > 0 for x in ext):
                raise ConfigError(f"{where}: {k} can be {min(ext, key=float)!r}; a followed key must be drawn "
                                  f"positive (not signed)")
            corners = [c * x ** e for c in corners for x in (min(ext), max(ext))]
        param = _param_of(v.key, bases, f"{src}: vary", tables)
        for x in (min(corners), max(corners)):
            if param is not None:
                try:
                    param.check(x, where)
                except ConfigError:  # said with 4 digits (a product of powers prints as 2.0000000000000002e-11)
                    param.check(float(f"{x:.4g}"), where)
                    raise
            elif not (SPECIAL[v.key][0] <= x <= SPECIAL[v.key][1]):
                raise ConfigError(f"{where}: can give {x:.6g}, outside {v.key}'s range "
                                  f"[{SPECIAL[v.key][0]:g}, {SPECIAL[v.key][1]:g}]")


def load_campaign(name_or_path: str | os.PathLike, controllers: list[str] | None = None,
                  service: dict | None = None) -> CampaignSpec:
    """Load and validate a campaign spec (configs/campaigns/NAME.yaml or a path); ``controllers`` replaces its
    list and ``service`` is merged into its ``service`` tables (and so its digest: the rows are another
    campaign's)."""
    path = resolve("campaigns", name_or_path)
    src = str(path)
    data = mapping(load_yaml(path), src, SPEC_KEYS)
    if controllers is not None:
        data["controllers"] = list(controllers)
    if service:
        merged = {t: dict(v or {}) for t, v in (data.get("service") or {}).items()}
        for table, values in service.items():
            merged.setdefault(table, {}).update(values)
        data["service"] = merged
    raw = json.loads(json.dumps(data, default=str))
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ConfigError(f"{src}: description = {description!r}: expected a string")
    role = data.get("role", "other")
    if role not in ROLES:
        raise ConfigError(f"{src}: role = {role!r}: expected one of {', '.join(ROLES)}")
    seed = data.get("seed", 0)
    if not (isinstance(seed, int) and not isinstance(seed, bool) and 0 <= seed < 2**63):
        raise ConfigError(f"{src}: seed = {seed!r}: expected an integer in [0, 2^63)")
    n = data.get("conditions", 100)
    if not (isinstance(n, int) and not isinstance(n, bool) and 1 <= n <= MAX_CONDITIONS):
        raise ConfigError(f"{src}: conditions = {n!r}: expected an integer in [1, {MAX_CONDITIONS}]")
    base = data.get("base", "realistic")
    base_names = [base] if isinstance(base, str) else base
    if not (isinstance(base_names, list) and base_names and all(isinstance(b, str) for b in base_names)):
        raise ConfigError(f"{src}: base = {base!r}: expected a scenario name or a non-empty list of them")
    if len(set(base_names)) != len(base_names):
        raise ConfigError(f"{src}: base = {base!r}: a scenario is listed twice")
    bases = {}
    for b in base_names:
        scen = load_scenario(b)
        if scen.name in bases:
            raise ConfigError(f"{src}: base = {base!r}: two entries are both named {scen.name!r}")
        if scen.run.duration_s <= 0:
            raise ConfigError(f"{src}: base {b!r} has duration_s = 0; a campaign run needs a positive duration")
        bases[scen.name] = scen
    names = list(bases)
    nominal = data.get("nominal", "base")
    nominal = "true" if nominal is True else nominal  # YAML reads a bare `true` as a boolean
    if nominal not in NOMINAL:
        raise ConfigError(f"{src}: nominal = {nominal!r}: expected one of {', '.join(NOMINAL)}")
    ctrls = data.get("controllers")
    if not (isinstance(ctrls, list) and ctrls and all(isinstance(c, str) for c in ctrls)):
        raise ConfigError(f"{src}: controllers = {ctrls!r}: expected a non-empty list of presets (NAME or "
                          f"NAME@ENTRY)")
    if len(set(ctrls)) != len(ctrls):
        raise ConfigError(f"{src}: controllers = {ctrls!r}: a controller is listed twice")
    reference = data.get("reference", "cascade-defaults")
    if not isinstance(reference, str):
        raise ConfigError(f"{src}: reference = {reference!r}: expected a preset name")
    for c in [*ctrls, reference]:
        for b in names:
            try:
                load_spec(c, b)
            except ConfigError as exc:
                raise ConfigError(f"{src}: controllers: {exc}") from None
    vary_raw = data.get("vary") or {}
    if not isinstance(vary_raw, dict):
        raise ConfigError(f"{src}: vary = {vary_raw!r}: expected a mapping of TABLE.KEY to a distribution")
    missions = _missions(data, src)
    tables = MISSION_TABLES if missions else TABLES
    vary = [_variation(str(k), vary_raw[k], bases, src, tables) for k in sorted(vary_raw, key=str)]
    _check_follows(vary, bases, src, tables)
    laws = data.get("guidance")
    if laws is not None:
        if not missions:
            raise ConfigError(f"{src}: guidance = {laws!r}: only in a mission campaign (missions: [PLAN, ...])")
        if not (isinstance(laws, list) and laws and all(isinstance(g, str) for g in laws)) or len(set(laws)) != len(laws):
            raise ConfigError(f"{src}: guidance = {laws!r}: expected a non-empty list of distinct guidance laws, "
                              f"from {', '.join(GUIDANCE.names())}")
        for g in laws:
            if g not in GUIDANCE.names():
                raise ConfigError(f"{src}: guidance = {g!r}: expected one of {', '.join(GUIDANCE.names())}")
        ctrls = [f"{c}{GUIDANCE_SEP}{g}" for c in ctrls for g in laws]
    if role in SEED_RANGES:
        lo, hi = SEED_RANGES[role]
        seeds = next((v for v in vary if v.key == "run.seed"), None)
        ok = seeds is not None and (
            (seeds.dist == "int" and lo <= seeds.args[0] and seeds.args[1] <= hi)
            or (seeds.dist == "choice" and all(isinstance(s, int) and lo <= s <= hi for s in seeds.args)))
        if not ok:
            raise ConfigError(f"{src}: vary.run.seed: a {role} campaign must draw its seeds (int or choice) from "
                              f"[{lo}, {hi}], so that train and heldout never share a realisation")
    if missions and data.get("service"):
        raise ConfigError(f"{src}: service: only in a course campaign (a mission run takes no service tables)")
    return CampaignSpec(path.stem, src, description, role, seed, n, bases, names, nominal, list(ctrls), reference,
                        vary, raw, missions, _service(data, src))


def _service(data: dict, src: str) -> dict:
    """The ``service`` key: {turn: {...}, damper: {...}}, each checked by its parameter table; {} if absent."""
    raw = mapping(data.get("service") or {}, f"{src}: service", SERVICE_KEYS)
    by_name = {t.name: t for t in SERVICE_TABLES}
    out = {}
    for table, values in raw.items():
        by_name[table].parse(values, f"{src}: service.{table}")  # one line naming the key, the value, the range
        out[table] = dict(values or {})
    return out


def _missions(data: dict, src: str) -> list[str]:
    """The ``missions`` key: plan files (paths, or bundled plans by name), each checked to load; [] if absent."""
    raw = data.get("missions")
    if raw is None:
        return []
    names = [raw] if isinstance(raw, str) else raw
    if not (isinstance(names, list) and names and all(isinstance(m, str) for m in names)) \
            or len(set(names)) != len(names):
        raise ConfigError(f"{src}: missions = {raw!r}: expected a plan file or a non-empty list of distinct ones "
                          f"(paths, or bundled plans by name)")
    out = []
    for m in names:
        try:
            path = bundled_plan(m)
            load_plan_file(path)
        except (UsageError, ConfigError) as exc:
            raise ConfigError(f"{src}: missions: {exc}") from None
        out.append(str(path))
    return out


def split_guidance(entry: str) -> tuple[str, str | None]:
    """A mission campaign's controller entry ``CONTROLLER+LAW`` -> (CONTROLLER, LAW); a plain entry -> (it, None)."""
    ctrl, sep, law = entry.rpartition(GUIDANCE_SEP)
    return (ctrl, law) if sep and law in GUIDANCE.names() else (entry, None)
