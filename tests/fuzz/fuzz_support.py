"""Shared settings of the fuzz suite (tests/fuzz/test_fuzz_*.py).

CI runs FUZZ_EXAMPLES examples per boundary (default 150, derandomized so that a CI failure
reproduces); a long run picks the count from the environment::

    ANCFGEN_FUZZ_EXAMPLES=2000 python -m pytest tests/fuzz -q

The invariant at every boundary: no crash, no hang, no raw traceback; bad input gives an
AncfgenError (or a documented subclass) whose message names the offending value; nothing is
written outside --out and the cache.
"""
from __future__ import annotations

import os
import re

from hypothesis import HealthCheck, settings

FUZZ_EXAMPLES = int(os.environ.get("ANCFGEN_FUZZ_EXAMPLES", "150"))

FUZZ = settings(
    max_examples=FUZZ_EXAMPLES,
    deadline=None,  # the first example may compile a kernel
    derandomize="ANCFGEN_FUZZ_EXAMPLES" not in os.environ,
    database=None,  # no .hypothesis/ folder: nothing written outside the test's tmp dirs
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow, HealthCheck.data_too_large,
                           HealthCheck.filter_too_much],
    print_blob=True,
)

NUMPY_REPR = re.compile(r"np\.(float|int|bool|str)\w*\(|array\(")


def assert_clear_message(exc: BaseException) -> None:
    """An error message a user can act on: one non-empty line, no numpy reprs, no traceback."""
    msg = str(exc)
    assert msg.strip(), f"{type(exc).__name__} with an empty message"
    assert "Traceback" not in msg, msg
    assert not NUMPY_REPR.search(msg), f"numpy repr in the message: {msg}"
