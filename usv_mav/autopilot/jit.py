"""Machine code for the control laws' kernels (optional, needs numba): the same functions, compiled.

Every controller keeps its law in pure module-level kernels (``kernel_advance`` and friends, scalars and tuples
only). Plain CPython runs them at about 150 us per 50 Hz call for ``vbac`` (20 internal 1 ms steps), several
times that on a companion computer's ARM core. :func:`compiled_advance` registers the very same function
objects with numba (``register_jitable`` leaves the Python functions untouched) and compiles the kind's
``kernel_advance``; :meth:`usv_mav.control.base.Controller.use_advance` makes a controller call it. The
results are bit for bit the plain ones (no fastmath; see usv_mav.experiments.fastsim for why the kernels write
``x ** 3.0``), which tests/unit/test_jit.py checks. Here, not in usv_mav.control, because it reads the environment and
writes a cache: the laws stay pure.

Compiled code is cached on disk (numba's cache), in a directory keyed by a hash of every kernel module, so an
edited law never runs stale machine code: compiling ``vbac`` takes about 5 s once per machine and 0.6 s to
load afterwards. The daemon compiles at start, before it opens a link (``compiled_kernels`` in its config).
"""

from __future__ import annotations

import hashlib
import inspect
import os
import warnings
from pathlib import Path

from ..common import units
from ..control import (adrc, base, cascade, estimator, observer, pid, rbf, reference, robust, saturation, servo,
                       shunting, tlc, vbac)

# Every module whose functions a control kernel may call (compiled code calls only registered functions).
CONTROL_KERNEL_MODULES = (units, base, observer, rbf, reference, robust, saturation, servo, shunting, tlc, estimator,
                          vbac, pid, cascade, adrc)
KERNELS = {vbac.VbacController: (vbac.kernel_start, vbac.kernel_advance),
           pid.PidController: (pid.kernel_start, pid.kernel_advance),
           cascade.CascadeController: (cascade.kernel_start, cascade.kernel_advance),
           adrc.AdrcController: (adrc.kernel_start, adrc.kernel_advance)}

_registered: set[str] = set()
_compiled: dict = {}
_warm: set = set()  # (controller class, constants' type, state's type) compiled and loaded


def available() -> bool:
    """numba importable and not switched off ($USV_NO_JIT=1 forces the plain path)."""
    if os.environ.get("USV_NO_JIT"):
        return False
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def cache_root() -> Path:
    """Where numba keeps compiled kernels ($USV_JIT_CACHE, else ~/.cache/usv-autopilot-numba)."""
    return Path(os.environ.get("USV_JIT_CACHE") or Path.home() / ".cache" / "usv-autopilot-numba")


def source_hash(modules) -> str:
    """Hash of these modules' sources and of this one: the key of a directory of compiled code."""
    h = hashlib.sha256()
    for mod in tuple(modules) + (inspect.getmodule(source_hash),):
        h.update(Path(mod.__file__).read_bytes())
    return h.hexdigest()[:16]


def register(modules) -> None:
    """Make every module-level function of these modules callable from compiled code (lazily compiled)."""
    from numba.extending import register_jitable

    for mod in modules:
        if mod.__name__ in _registered:
            continue
        for obj in list(vars(mod).values()):
            if inspect.isfunction(obj) and obj.__module__ == mod.__name__:
                register_jitable(obj)
        _registered.add(mod.__name__)


def njit_cached(fn, modules, key: str):
    """``fn`` compiled by numba with its on-disk cache in cache_root()/source_hash(modules)/key.

    numba's cache watches only the file of the cached function, not the kernels it calls in other files, hence
    the hash of all of them in the path; one ``key`` per function family, since numba's cache index does not key
    on closure variables."""
    import numba

    register(modules)
    numba.config.CACHE_DIR = str(cache_root() / source_hash(modules) / key)
    return numba.njit(cache=True, fastmath=False)(fn)


def compiled_advance(ctrl_cls):
    """The compiled ``kernel_advance`` of a controller kind (None: the kind has no kernels)."""
    if ctrl_cls not in KERNELS:
        return None
    got = _compiled.get(ctrl_cls)
    if got is None:
        got = _compiled[ctrl_cls] = njit_cached(KERNELS[ctrl_cls][1], CONTROL_KERNEL_MODULES,
                                                f"advance-{ctrl_cls.KIND}")
    return got


def _start_state(ctrl) -> tuple:
    """A start state of ``ctrl``'s kind for its constants (what a warm-up call and a type check need)."""
    return KERNELS[type(ctrl)][0](ctrl._c, 0.0, 0.0, 0.0)


def _compiled_for(ctrl, start: tuple) -> tuple:
    """(kind, numba's type of the constants, of the state): what one compiled version of a kernel is for."""
    import numba

    return type(ctrl), numba.typeof(ctrl._c), numba.typeof(start)


def warm_up(ctrl) -> bool:
    """Compile (or load from the cache) ``ctrl``'s kernel for its constants now, by one call on a start state,
    so that no call in the control loop pays numba's compilation (seconds). False: the kind has no kernels."""
    fn = compiled_advance(type(ctrl))
    if fn is None:
        return False
    import numba

    start = _start_state(ctrl)
    with warnings.catch_warnings():  # the RBF weights are a list: numba's "reflected list", to be replaced
        warnings.simplefilter("ignore", numba.NumbaPendingDeprecationWarning)
        fn(ctrl._c, start, 1, 1e-3, 0.0, 0.0, 0.0)
    _warm.add(_compiled_for(ctrl, start))
    return True


def bind(ctrl) -> bool:
    """Make ``ctrl`` run its compiled kernel if one was warmed up for its constants' types; else the plain one
    (a live parameter that changes a type, e.g. the RBF network's size, would otherwise compile for seconds in
    the middle of the loop). Returns whether the compiled kernel runs."""
    fn = _compiled.get(type(ctrl))
    ok = fn is not None and _compiled_for(ctrl, _start_state(ctrl)) in _warm
    ctrl.use_advance(fn if ok else None)
    return ok
