"""Build the core's kernels ahead of time into an extension module, at set-up (numba's ``pycc``).

``python -m voxgrasp.core.aot [CONFIG.toml ...]`` (the Makefile's venv step runs it after the warm-up)
plans the warm-up's boxes through numba (:func:`voxgrasp.core.warmup.warm_up`) to learn the argument types
a plan passes each kernel, then compiles, for every kernel and type, a wrapper that takes the kernel's
arguments with its tuples flattened and calls the kernel (numba compiles the kernel itself with its own
options, for this machine's CPU).  It writes ``_aot_kernels*.so`` beside this file, then the manifest
``_aot_kernels.json`` (the kernels, their argument types, a digest of their sources, the Python, numpy and
CPU they were built for); :mod:`voxgrasp.core.jit` uses the module only when the manifest matches.  A
process that plans through it does not import numba: a plan process starts about twice as fast
(docs/bench.md).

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

__all__ = ["KERNELS", "build"]

#: The kernels compiled ahead of time: ``module:function`` (every kernel a plan calls).
KERNELS = (
    "voxgrasp.core.voxel_fill:_run_filter",
    "voxgrasp.core.voxel_fill:_flood",
    "voxgrasp.core.voxel_fill:_grow",
    "voxgrasp.core.search.kernel:_search_kernel",
    "voxgrasp.core.search.kernel:_surface_gap",
    "voxgrasp.core.scoring.gravity_balance:_f2_kernel",
)

_HERE = Path(__file__).resolve().parent


def _spec(t) -> list:
    """The type check :mod:`voxgrasp.core.jit` makes for an argument of numba type ``t``."""
    import numpy as np
    from numba import types as nt

    if isinstance(t, nt.Array):
        if t.layout != "C":
            raise ValueError(f"{t}: only C-contiguous arrays are compiled ahead of time")
        return ["array", np.dtype(str(t.dtype) if t.dtype != nt.boolean else "bool").str, t.ndim]
    if isinstance(t, nt.Boolean):
        return ["bool", "", 0]
    if isinstance(t, nt.Integer):
        return ["int", "", 0]
    if isinstance(t, nt.Float):
        return ["float", "", 0]
    raise ValueError(f"{t}: no ahead-of-time argument type")


def _writable(t):
    from numba import types as nt

    return t.copy(readonly=False) if isinstance(t, nt.Array) and not t.mutable else t


def build(config_paths=()) -> dict:
    """Learn the kernels' argument types from the warm-up's plans, compile them, and write the module and manifest.

    Parameters
    ----------
    config_paths : sequence of path-like
        TOML configuration files planned with besides the defaults (:func:`voxgrasp.core.warmup.warm_up`).

    Returns
    -------
    dict
        The manifest written.
    """
    from numba import types as nt
    from numba.core.codegen import AOTCodeLibrary
    from numba.pycc import CC

    from voxgrasp.core.jit import _environment, source_stamp
    from voxgrasp.core.warmup import warm_up

    warm_up(config_paths)  # through numba (it says so), whose dispatchers record the types
    exports, sources = [], set()
    with tempfile.TemporaryDirectory() as tmp:
        cc = CC("_aot_kernels")
        cc.output_dir = tmp
        cc.target_cpu = "host"
        # The kernels arrive as numba's JIT compiled and optimized them (their libraries are linked in); a second
        # optimization of the whole module re-inlines the search kernel's separately vectorised passes and made
        # it 5-10 % slower than numba's own code, so only the thin wrappers stay unoptimized
        AOTCodeLibrary._optimize_final_module = lambda self: None
        for entry in KERNELS:
            mod_name, fn_name = entry.split(":")
            module = importlib.import_module(mod_name)
            sources.add(Path(module.__file__).resolve().relative_to(_HERE).as_posix())
            dispatcher = getattr(module, fn_name).dispatcher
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
        manifest_path = _HERE / "_aot_kernels.json"  # beside this file, where core/jit.py looks
        manifest_path.unlink(missing_ok=True)  # the old manifest never describes the new module
        shutil.move(str(built), _HERE / built.name)
    import numba

    manifest = {"numba": numba.__version__, "sources": sorted(sources),
                "stamp": source_stamp([_HERE / s for s in sources]), "environment": _environment(), "exports": exports}
    tmp_manifest = manifest_path.with_suffix(".json.part")
    tmp_manifest.write_text(json.dumps(manifest, indent=1))
    tmp_manifest.replace(manifest_path)
    return manifest


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m voxgrasp.core.aot", description=__doc__.split("\n\n")[0])
    parser.add_argument("config", nargs="*", help="TOML configuration files to plan with besides the defaults")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    try:
        manifest = build(args.config)
    except Exception as exc:  # set-up goes on without it: plans then load numba's cache
        print(f"voxgrasp ahead-of-time build failed, plans will use numba's cache: {type(exc).__name__}: {exc}",
              file=sys.stderr)
        return 0
    print(f"voxgrasp ahead-of-time kernels: {len(manifest['exports'])} functions ({time.perf_counter() - t0:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
