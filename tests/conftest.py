"""Suite-wide fixtures."""

from __future__ import annotations

import signal

import pytest


@pytest.fixture(autouse=True)
def _ctrl_c_is_a_keyboard_interrupt():
    # Launched in the background by a non-interactive shell (`cmd &`), Python starts with
    # SIGINT ignored, and parapath rightly keeps an ignored SIGINT ignored; the tests that
    # send themselves a SIGINT to stand for Ctrl-C need Python's usual handler.
    saved = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, saved)
