"""The test session's own set-up (conftest.py): under xdist, the tests that share a module-scoped
fixture run on one worker, so the fixture (test_determinism's two full generations) runs once."""
from __future__ import annotations


def test_module_fixture_users_are_grouped_and_others_are_not(request):
    items = request.session.items
    groups = {}
    for it in items:
        m = it.get_closest_marker("xdist_group")
        groups[it.nodeid] = (m.args[0] if m and m.args else m.kwargs.get("name") if m else None)
    det = [n for n in groups if n.startswith("tests/generator/test_determinism.py::test_hash_seed")]
    if not det:  # a run of selected files only
        return
    assert {groups[n] for n in groups if "generated_twice" in
            next(it for it in items if it.nodeid == n).fixturenames} == {"test_determinism"}
    # a module without module-scoped fixtures of its own stays distributed test by test
    assert all(groups[n] is None for n in groups if n.startswith("tests/runtime/system/test_validate.py::"))


def test_xdist_schedules_by_group(request, monkeypatch):
    import pytest
    pytest.importorskip("xdist")
    import conftest
    import xdist.scheduler

    class Config:
        def __init__(self, dist):
            self.dist = dist

        def getvalue(self, name):
            return {"dist": self.dist}[name]

    made = []
    monkeypatch.setattr(xdist.scheduler, "LoadGroupScheduling", lambda config, log: made.append(config) or "group")
    assert conftest.pytest_xdist_make_scheduler(Config("load"), None) == "group"  # what -n N alone gives
    assert conftest.pytest_xdist_make_scheduler(Config("loadfile"), None) is None  # an explicit choice stays
    assert len(made) == 1
    if hasattr(request.config, "workerinput"):  # in a worker: group names are sent to the scheduler
        assert request.config.option.loadgroup is True
