"""Test-session set-up shared by every file.

Under pytest-xdist (``-n auto``) the default distribution sends single tests to whichever worker
is free, so a module-scoped fixture runs once on *every* worker that gets one of its module's
tests: test_determinism's generation of every built-in element twice (the suite's largest cost)
ran once per worker. Here the tests that use a module-scoped fixture of their own module are put
in one xdist group per module, and ``-n`` distributes by group (``--dist loadgroup``): each such
fixture runs once, the other tests are still balanced one by one.
"""
from __future__ import annotations

import pytest


def pytest_configure(config: pytest.Config) -> None:
    # A worker sends its tests' group names only when it was started for --dist loadgroup; send
    # them always (the plain load scheduler ignores them).
    if hasattr(config, "workerinput"):
        config.option.loadgroup = True


@pytest.hookimpl(tryfirst=True, optionalhook=True)
def pytest_xdist_make_scheduler(config: pytest.Config, log):
    """"-n N" alone means --dist load: schedule by group instead (load plus the groups below). An
    explicit --dist other than load is left alone."""
    if config.getvalue("dist") == "load":
        from xdist.scheduler import LoadGroupScheduling
        return LoadGroupScheduling(config, log)
    return None


def _uses_module_fixture(item: pytest.Item) -> bool:
    info = getattr(item, "_fixtureinfo", None)
    if info is None:
        return False
    mod = getattr(item, "module", None)
    for defs in info.name2fixturedefs.values():
        for d in defs:
            # the module's own fixtures (not session-wide ones from plugins)
            if d.scope == "module" and mod is not None and getattr(d.func, "__module__", None) == mod.__name__:
                return True
    return False


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if _uses_module_fixture(item) and item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))


@pytest.fixture(params=["python", "native"])
def engine(request) -> str:
    """Each serial engine in turn (runtime/engines/python.py, runtime/engines/native/); the native
    one is skipped when it is not built."""
    from ancfgen.runtime import native
    if request.param == "native" and not native.available():
        pytest.skip("native engine not built")
    return request.param
