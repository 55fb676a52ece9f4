"""Compiled functions of the planning core: ahead-of-time machine code when set-up built it, numba otherwise.

The core's kernels (the candidate search, the surface gap, F2, the voxel fill) are declared with
:func:`njit`, which takes numba's ``njit`` options but creates nothing at import.  On the first call of
a :class:`Kernel`:

* if set-up built the ahead-of-time module (:mod:`voxgrasp.core.aot`: ``python -m voxgrasp.core.aot``,
  run by the Makefile's venv step) and its manifest matches these sources, this Python, numpy and CPU,
  and the arguments' types are ones it was built for, the call goes to that module's machine code, and
  numba is not imported at all (numba's import and its first dispatch cost a plan process about 1 s
  of its start-up);
* else the function is compiled, or loaded from numba's on-disk cache, by numba as any ``@numba.njit``
  function (``cache=True`` is passed through): the same code, a slower start.

``VOXGRASP_JIT=1`` in the environment forces the second path (profiling, and the tests that compare the
two).  Both paths run the same numba-compiled code with the same options; tests/test_aot.py checks that
their outputs are identical.

A kernel that calls other kernels finds them as numba dispatchers: when a :class:`Kernel` creates its
dispatcher, the kernels its code names are created first and replace the module's globals of the same
name, which is what numba reads when it compiles the caller.
"""

from __future__ import annotations

import importlib
import json
import os
import sys
from pathlib import Path

import numpy as np

__all__ = ["njit", "Kernel", "aot_status", "use_numba_only", "AOT_MODULE", "source_stamp"]

#: The ahead-of-time module's name (beside this file; see :mod:`voxgrasp.core.aot`).
AOT_MODULE = "voxgrasp.core._aot_kernels"
_MANIFEST = Path(__file__).with_name("_aot_kernels.json")


class Kernel:
    """A numba-compilable function whose dispatcher is created on first use (:func:`njit`).

    Calls go to the ahead-of-time module when it holds this function for the arguments' types, else to
    :attr:`dispatcher`; any other attribute (``signatures``, ``py_func``, ``stats`` ...) is the
    dispatcher's.
    """

    def __init__(self, py_func, options: dict):
        self.py_func = py_func
        self.options = options
        self.name = f"{py_func.__module__}.{py_func.__qualname__}"
        self._dispatcher = None
        self.__doc__ = py_func.__doc__
        self.__name__ = py_func.__name__
        self.__qualname__ = py_func.__qualname__
        self.__module__ = py_func.__module__

    @property
    def dispatcher(self):
        """The numba dispatcher (numba imported, the kernels this one calls created first)."""
        if self._dispatcher is None:
            import numba

            glb = self.py_func.__globals__
            for name in self.py_func.__code__.co_names:
                callee = glb.get(name)
                if isinstance(callee, Kernel):
                    glb[name] = callee.dispatcher
            self._dispatcher = numba.njit(**self.options)(self.py_func)
        return self._dispatcher

    def __call__(self, *args):
        if not _STATUS:
            _STATUS.update(_load())
        for specs, groups, fn in _STATUS["entries"].get(self.name, ()):
            flat = _flatten(args, groups)
            if flat is not None and _matches(flat, specs):
                return fn(*flat)
        return self.dispatcher(*args)

    def __getattr__(self, attr):
        if attr.startswith("__") or attr in ("py_func", "options", "name", "_dispatcher"):
            raise AttributeError(attr)
        return getattr(self.dispatcher, attr)

    def __repr__(self) -> str:
        return f"Kernel({self.name})"


def njit(**options):
    """Declare a core kernel: ``@njit(cache=True, fastmath=...)`` with numba's options (see :class:`Kernel`)."""

    def wrap(py_func):
        return Kernel(py_func, options)

    return wrap


def _flatten(args, groups):
    """The arguments with the tuples the module's functions take flattened, or None if they do not fit."""
    if len(args) != len(groups):
        return None
    flat = []
    for a, g in zip(args, groups):
        if g < 0:
            flat.append(a)
        elif isinstance(a, tuple) and len(a) == g:
            flat.extend(a)
        else:
            return None
    return flat


def _matches(flat, specs) -> bool:
    """Whether every argument has the type the compiled function was built for."""
    if len(flat) != len(specs):
        return False
    for a, (kind, dtype, ndim) in zip(flat, specs):
        if kind == "array":
            if not (isinstance(a, np.ndarray) and a.dtype.str == dtype and a.ndim == ndim and a.flags.c_contiguous):
                return False
        elif kind == "float":
            if not isinstance(a, (float, int, np.floating, np.integer)) or isinstance(a, (bool, np.bool_)):
                return False
        elif kind == "int":
            if not isinstance(a, (int, np.integer)) or isinstance(a, (bool, np.bool_)):
                return False
        elif kind == "bool":
            if not isinstance(a, (bool, np.bool_)):
                return False
        else:
            return False
    return True


def source_stamp(files) -> str:
    """A digest of the kernels' source files (the manifest is valid only for the sources it was built from)."""
    import hashlib

    h = hashlib.sha256()
    for f in sorted(str(Path(f).resolve()) for f in files):
        h.update(Path(f).name.encode())
        h.update(Path(f).read_bytes())
    return h.hexdigest()


def _environment() -> dict:
    """What the module's machine code depends on besides the sources: Python, numpy's ABI and the CPU."""
    return {"python": sys.version.split()[0], "numpy": np.__version__.split(".")[0], "cpu": _cpu_flags()}


def _cpu_flags() -> str:
    """The CPU's feature flags (the module is compiled for the host CPU), from /proc/cpuinfo where present."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags"):
                import hashlib

                return hashlib.sha256(line.split(":", 1)[1].strip().encode()).hexdigest()[:16]
    except OSError:
        pass
    import platform

    return platform.processor() or platform.machine()


_STATUS: dict = {}


def aot_status() -> dict:
    """Whether the ahead-of-time module is used, and why not if it is not (``{"used": bool, "reason": str}``)."""
    if not _STATUS:
        _STATUS.update(_load())
    return {k: v for k, v in _STATUS.items() if k != "entries"}


def use_numba_only() -> None:
    """From now on in this process (and its children), call every kernel through numba (``VOXGRASP_JIT=1``)."""
    os.environ["VOXGRASP_JIT"] = "1"
    _STATUS.clear()
    _STATUS.update(_load())


def _load() -> dict:
    if os.environ.get("VOXGRASP_JIT", "") not in ("", "0"):
        return {"used": False, "reason": "VOXGRASP_JIT is set", "entries": {}}
    if not _MANIFEST.exists():
        return {"used": False, "reason": "not built (python -m voxgrasp.core.aot)", "entries": {}}
    try:
        manifest = json.loads(_MANIFEST.read_text())
        files = [Path(__file__).parent / f for f in manifest["sources"]]
        if manifest["stamp"] != source_stamp(files):
            return {"used": False, "reason": "the kernels' sources changed since it was built", "entries": {}}
        if manifest["environment"] != _environment():
            return {"used": False, "reason": "built for another Python, numpy or CPU", "entries": {}}
        module = importlib.import_module(AOT_MODULE)
    except (OSError, ValueError, KeyError, ImportError) as exc:
        return {"used": False, "reason": f"unusable: {exc}", "entries": {}}
    entries: dict = {}
    for e in manifest["exports"]:
        specs = [tuple(s) for s in e["specs"]]
        entries.setdefault(e["kernel"], []).append((specs, e["groups"], getattr(module, e["symbol"])))
    return {"used": True, "reason": f"built with numba {manifest['numba']}", "entries": entries}
