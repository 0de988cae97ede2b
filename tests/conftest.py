"""Test configuration: hypothesis is derandomized on CI so every CI run checks the same cases;
a whole-suite run on several xdist workers first fills numba's cache (``warm_kernels.py``)."""

import os
import subprocess
import sys
import time
from pathlib import Path

from hypothesis import settings

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("dev", deadline=None, print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "dev")


import pytest  # noqa: E402


@pytest.fixture(autouse=True, scope="session")
def _private_cache_dir(tmp_path_factory):
    """`usvswarm map` caches land polygons in the user's cache: tests use a private one."""
    old = os.environ.get("USVSWARM_CACHE_DIR")
    os.environ["USVSWARM_CACHE_DIR"] = str(tmp_path_factory.mktemp("usvswarm-cache"))
    yield
    if old is None:
        os.environ.pop("USVSWARM_CACHE_DIR", None)
    else:
        os.environ["USVSWARM_CACHE_DIR"] = old


_WARM_TIMEOUT_S = 900.0


def _full_run(config) -> bool:
    """True when pytest runs the whole suite (no paths given, or only the tests folder)."""
    here = Path(__file__).resolve().parent
    args = [a for a in config.args if not a.startswith("-")]
    return not args or all(Path(a).resolve() == here for a in args)


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_setupnodes(config, specs):
    """Before the xdist workers start, fill numba's cache with the big kernels, the parts of
    ``tests/warm_kernels.py`` side by side (one process each): otherwise every worker
    compiles them at once. Only for a whole-suite run on more than one worker."""
    if len(specs) < 2 or not _full_run(config):
        return
    script = Path(__file__).resolve().parent / "warm_kernels.py"
    t0 = time.perf_counter()
    procs = [subprocess.Popen([sys.executable, str(script), part], stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True)
             for part in ("engine-threaded", "pipeline-serial")]
    for proc in procs:
        try:
            _, err = proc.communicate(timeout=_WARM_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
        if proc.returncode != 0:  # the workers compile what is missing
            last = (err or "").strip().splitlines()[-1:] or ["no message"]
            sys.stderr.write(f"numba cache warm-up {proc.args[-1]} failed: {last[0]}\n")
    sys.stderr.write(f"numba cache warm-up: {time.perf_counter() - t0:.0f} s\n")
