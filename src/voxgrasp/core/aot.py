"""Build the core's kernels ahead of time into an extension module, at set-up (numba's ``pycc``).

``python -m voxgrasp.core.aot [CONFIG.toml ...]`` (the Makefile's venv step runs it after the warm-ups)
plans the warm-up's boxes through numba (:func:`voxgrasp.core.warmup.warm_up`) to learn the argument types
a plan passes each kernel, then compiles, for every kernel and type, a wrapper that takes the kernel's
arguments with its tuples flattened and calls the kernel (numba compiles the kernel itself with its own
options, for this machine's CPU).  It writes ``_aot_kernels*.so`` beside this file, then the manifest
``_aot_kernels.json`` (the module's name, the kernels, their argument types, a digest of their sources, the
Python, numpy and CPU they were built for); :mod:`voxgrasp.core.jit` uses the module only when the manifest
matches.  A process that plans through it does not import numba: a plan process starts about three times
as fast (docs/bench.md).  :func:`build` serves any package: :mod:`voxgrasp.robot.aot` builds the robot's
kernels into ``voxgrasp/robot/`` the same way.

Without a C compiler the build fails with one line and set-up goes on: plans then run through numba's
cache as before.
"""

from __future__ import annotations

import argparse
import importlib
import json
import shutil
import sys
import sysconfig
import tempfile
import time
from pathlib import Path

__all__ = ["KERNELS", "build", "run"]

#: The core's kernels compiled ahead of time: ``module:function`` (every kernel a plan calls).
KERNELS = (
    "voxgrasp.core.voxel_fill:_run_filter",
    "voxgrasp.core.voxel_fill:_flood",
    "voxgrasp.core.voxel_fill:_grow",
    "voxgrasp.core.search.kernel:_search_kernel",
    "voxgrasp.core.search.kernel:_surface_gap",
    "voxgrasp.core.scoring.gravity_balance:_f2_kernel",
)


def _spec(t) -> list:
    """The type check :mod:`voxgrasp.core.jit` makes for an argument of numba type ``t``."""
    import numpy as np
    from numba import types as nt

    if isinstance(t, nt.Array):
        return ["array", np.dtype(str(t.dtype)).str, t.ndim, t.layout]
    if isinstance(t, nt.Boolean):
        return ["bool", "", 0, ""]
    if isinstance(t, nt.Integer):
        return ["int", "", 0, ""]
    if isinstance(t, nt.Float):
        return ["float", "", 0, ""]
    raise ValueError(f"{t}: no ahead-of-time argument type")


def _writable(t):
    from numba import types as nt

    return t.copy(readonly=False) if isinstance(t, nt.Array) and not t.mutable else t


def build(kernels, package: str, warm) -> dict:
    """Learn the kernels' argument types from ``warm()``, compile them, and write the package's module and manifest.

    Parameters
    ----------
    kernels : sequence of str
        ``module:function`` of every kernel (each a :class:`voxgrasp.core.jit.Kernel`) in ``package``.
    package : str
        The package the module is written into (``voxgrasp.core``: ``voxgrasp/core/_aot_kernels*.so``).
    warm : callable
        Runs the kernels through numba (after :func:`voxgrasp.core.jit.use_numba_only`), so that their
        dispatchers hold every argument type a real call passes.

    Returns
    -------
    dict
        The manifest written.
    """
    from numba import types as nt
    from numba.core.codegen import AOTCodeLibrary
    from numba.pycc import CC

    from voxgrasp.core.jit import MANIFEST_NAME, Kernel, _environment, source_stamp, use_numba_only

    out_dir = Path(importlib.import_module(package).__file__).resolve().parent
    use_numba_only()
    warm()
    exports, sources = [], set()
    manifest_path = out_dir / MANIFEST_NAME
    with tempfile.TemporaryDirectory() as tmp:
        cc = CC("_aot_kernels")
        cc.output_dir = tmp
        cc.target_cpu = "host"
        # The kernels arrive as numba's JIT compiled and optimized them (their libraries are linked in); a second
        # optimization of the whole module re-inlines the search kernel's separately vectorised passes and made
        # it 5-10 % slower than numba's own code, so only the thin wrappers stay unoptimized
        AOTCodeLibrary._optimize_final_module = lambda self: None
        for entry in kernels:
            mod_name, fn_name = entry.split(":")
            module = importlib.import_module(mod_name)
            sources.add(Path(module.__file__).resolve().relative_to(out_dir).as_posix())
            obj = getattr(module, fn_name)
            dispatcher = obj.dispatcher if isinstance(obj, Kernel) else obj  # a callee's global is its dispatcher
            if not dispatcher.signatures:
                raise ValueError(f"{entry}: the warm-up never called it")
            seen = set()
            for i, sig in enumerate(dispatcher.signatures):
                flat, groups = [], []
                for t in sig:
                    if isinstance(t, nt.BaseTuple):
                        groups.append(len(t.types))
                        flat.extend(_writable(x) for x in t.types)
                    else:
                        groups.append(-1)
                        flat.append(_writable(t))
                key = tuple(flat)
                if key in seen:
                    continue
                seen.add(key)
                ret = dispatcher.overloads[sig].signature.return_type
                names = [f"a{k}" for k in range(len(flat))]
                at = iter(names)
                call = [next(at) if g < 0 else "(" + ", ".join(next(at) for _ in range(g)) + ",)" for g in groups]
                symbol = f"{mod_name.rsplit('.', 1)[-1]}__{fn_name.lstrip('_')}__{i}"
                namespace = {"_k": dispatcher}
                exec(f"def {symbol}({', '.join(names)}):\n    return _k({', '.join(call)})\n", namespace)
                cc.export(symbol, ret(*flat))(namespace[symbol])
                exports.append({"kernel": f"{mod_name}.{fn_name}", "symbol": symbol, "groups": groups,
                                "specs": [_spec(t) for t in flat]})
        cc.compile()
        suffix = sysconfig.get_config_var("EXT_SUFFIX")
        built = Path(tmp) / f"_aot_kernels{suffix}"
        manifest_path.unlink(missing_ok=True)  # the old manifest never describes the new module
        shutil.move(str(built), out_dir / built.name)
    import numba

    manifest = {"module": f"{package}._aot_kernels", "numba": numba.__version__, "sources": sorted(sources),
                "stamp": source_stamp([out_dir / s for s in sources]), "environment": _environment(), "exports": exports}
    tmp_manifest = manifest_path.with_suffix(".json.part")
    tmp_manifest.write_text(json.dumps(manifest, indent=1))
    tmp_manifest.replace(manifest_path)
    return manifest


def run(kernels, package: str, warm, prog: str) -> int:
    """:func:`build`, reported in one line; a failure is reported and set-up goes on (exit 0): numba's cache serves."""
    t0 = time.perf_counter()
    try:
        manifest = build(kernels, package, warm)
    except Exception as exc:  # set-up goes on without it: the kernels then load from numba's cache
        print(f"{prog}: ahead-of-time build failed, the kernels will load from numba's cache: "
              f"{type(exc).__name__}: {exc}", file=sys.stderr)
        return 0
    print(f"voxgrasp ahead-of-time kernels of {package}: {len(manifest['exports'])} functions "
          f"({time.perf_counter() - t0:.1f} s)")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m voxgrasp.core.aot", description=__doc__.split("\n\n")[0])
    parser.add_argument("config", nargs="*", help="TOML configuration files to plan with besides the defaults")
    args = parser.parse_args(argv)
    from voxgrasp.core.warmup import warm_up

    return run(KERNELS, "voxgrasp.core", lambda: warm_up(args.config), "python -m voxgrasp.core.aot")


if __name__ == "__main__":
    sys.exit(main())
