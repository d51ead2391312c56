"""The kernels' cache: after ``loadshare compile-kernels``, a node's start-up compiles nothing.

A fresh install compiled the defaults' kernels for 85 s inside the first node launch (a ROS
benchmark's node did not connect within its minute); ``scripts/setup.sh`` now fills the cache.
Each check runs in a fresh interpreter, as a node starts: numba's per-kernel statistics count a
cache miss for every signature it had to compile.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"

_COUNT_MISSES = """
import json, sys
from numba.core.registry import CPUDispatcher
from loadshare.kernel_cache import warm_up
from loadshare.params import ControllerParams
warm_up(ControllerParams())
kernels = {id(v): v for name, m in list(sys.modules.items()) if name.startswith("loadshare")
           for v in vars(m).values() if isinstance(v, CPUDispatcher) and v.signatures}
print(json.dumps({
    "kernels": sorted(k.py_func.__qualname__ for k in kernels.values()),
    "hits": sum(sum(k.stats.cache_hits.values()) for k in kernels.values()),
    "misses": {k.py_func.__qualname__: sum(k.stats.cache_misses.values())
               for k in kernels.values() if sum(k.stats.cache_misses.values())},
}))
"""


def _python(*args: str) -> str:
    env = {**os.environ, "PYTHONPATH": f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    done = subprocess.run(
        [sys.executable, *args], env=env, capture_output=True, text=True, timeout=600, check=True
    )
    return done.stdout.strip().splitlines()[-1]


def test_after_compile_kernels_the_node_warm_up_loads_every_kernel_from_the_cache() -> None:
    seconds = json.loads(_python("-m", "loadshare.cli", "compile-kernels", "--json", "-q"))
    parts = ("controller_defaults_s", "simulated_defaults_s", "simulated_thesis_s")
    assert set(seconds) == {*parts, "total_s"}
    assert all(seconds[p] > 0 for p in parts)
    assert abs(seconds["total_s"] - sum(seconds[p] for p in parts)) < 1e-9

    counts = json.loads(_python("-c", _COUNT_MISSES))
    # the defaults' chain ran: the field model (its step, with numpy's BLAS), safety filter (one
    # call with daqp's C solver where it is bound, else two around daqp.solve), whole-body IK,
    # display costmap (its updater)
    from loadshare.safety import _daqp_binding

    filter_kernels = ({"filter_step"} if _daqp_binding.AVAILABLE
                      else {"filter_prepare", "filter_finish"})
    assert {"model_step", *filter_kernels, "arm_command", "serve"} <= set(counts["kernels"])
    assert counts["misses"] == {}
    assert counts["hits"] >= len(counts["kernels"])
