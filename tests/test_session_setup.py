"""The test session's set-up in ``tests/conftest.py``."""

import sys

from tests.conftest import ROOMY_SLOTS


def test_tests_run_above_the_roomy_frame():
    """Every test's frames sit above the frame whose chunk holds them (``_call_roomy``)."""
    frame, sizes = sys._getframe(), []
    while frame is not None:
        sizes.append(frame.f_code.co_stacksize)
        frame = frame.f_back
    assert max(sizes) >= ROOMY_SLOTS
