"""Test configuration: hypothesis is derandomized on CI so every CI run checks the same cases."""

import os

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
