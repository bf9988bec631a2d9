"""Where the bundled YAML lives and how any YAML file is read strictly.

The bundled configs (vehicles, controller presets, scenarios, campaigns, the autopilot configs) ship as the
package data ``usv_mav.configs`` (the top-level ``configs/`` folder of the source tree), found with
``importlib.resources``, so a wheel installed on a companion computer has them too. ``$USV_CONFIG_DIR``
replaces the bundled folder; a name that is an existing ``.yaml`` path is loaded from there instead.
"""

from __future__ import annotations

import copy
import os
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

import yaml

from .errors import ConfigError

PACKAGE = "usv_mav.configs"


def bundled_dir() -> Path:
    """The bundled configs folder (a real folder: setuptools installs package data as files)."""
    return Path(str(resources.files(PACKAGE)))


def configs_dir() -> Path:
    env = os.environ.get("USV_CONFIG_DIR")
    return Path(env) if env else bundled_dir()


# libyaml's parser where PyYAML has it (the same safe constructor, about 8x faster: an in-process run loads
# three presets to build the autopilot's parameter store), and parsed files kept by (path, mtime, size).
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_PARSED: dict[tuple, Any] = {}


def load_yaml(path: Path) -> Any:
    """The parsed file (a fresh copy: callers may change it); an edited file is parsed again."""
    try:
        st = os.stat(path)
        key = (str(path), st.st_ino, st.st_mtime_ns, st.st_size)
        if key in _PARSED:
            return copy.deepcopy(_PARSED[key])
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        data = yaml.load(text, Loader=_LOADER)
        if len(_PARSED) > 256:
            _PARSED.clear()
        _PARSED[key] = copy.deepcopy(data)
        return data
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or "invalid YAML"
        raise ConfigError(f"{path}:{where}: {problem}") from None


def available(kind: str) -> list[str]:
    d = configs_dir() / kind
    return sorted(p.stem for p in d.glob("*.yaml")) if d.is_dir() else []


def resolve(kind: str, name_or_path: str | os.PathLike, also: tuple[str, ...] = ()) -> Path:
    """configs/<kind>/<name>.yaml (then configs/<a>/<name>.yaml for each kind a in ``also``), or the given path
    if it is a file."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") and p.is_file():
        return p
    for k in (kind, *also):
        cand = configs_dir() / k / f"{name_or_path}.yaml"
        if cand.is_file():
            return cand
    singular = kind[:-1] if kind.endswith("s") else kind
    names = [n for k in (kind, *also) for n in available(k)]
    raise ConfigError(f"{singular} = {str(name_or_path)!r}: no such file or bundled name; expected a .yaml "
                      f"path or one of {', '.join(names) or '(none)'}")


def is_bundled(path: Path) -> bool:
    """Whether ``path`` is one of the bundled files (which tools must not overwrite without --force)."""
    try:
        Path(path).resolve().relative_to(bundled_dir().resolve())
    except ValueError:
        return False
    return True


def mapping(data: Any, source: str, allowed: tuple[str, ...]) -> dict:
    """A top-level mapping whose keys are all in ``allowed`` (None is the empty mapping)."""
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: expected a mapping at the top level, got {type(data).__name__}")
    for key in data:
        if key not in allowed:
            raise ConfigError(f"{source}: unknown key {key!r}; allowed: {', '.join(allowed)}")
    return dict(data)
