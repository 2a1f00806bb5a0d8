"""Ctrl-C around compiled kernels (``core.interrupt``), in-process and without Numba: a
SIGINT during :func:`deferred_sigint` is delivered once, after the block; under
:func:`sigint_guard` it raises at once in Python code but waits for a callback from
compiled code (``numba/core/serialize.py: _numba_unpickle``) to return."""

import os
import signal
import time

import pytest

from qcmotion.core.interrupt import deferred_sigint, sigint_guard


@pytest.fixture(autouse=True)
def default_handler():
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, old)


def _ctrl_c() -> None:
    os.kill(os.getpid(), signal.SIGINT)


def test_deferred_sigint_holds_the_signal_until_the_block_ends():
    ran = []
    with pytest.raises(KeyboardInterrupt):
        with deferred_sigint():
            _ctrl_c()
            time.sleep(0.05)  # a pending handler would run here
            ran.append("rest of the block")
    assert ran == ["rest of the block"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_nested_deferred_blocks_deliver_once_from_the_outer_one():
    ran = []
    with pytest.raises(KeyboardInterrupt):
        with deferred_sigint():
            with deferred_sigint():
                _ctrl_c()
                time.sleep(0.05)
            ran.append("after the inner block")
    assert ran == ["after the inner block"]


def test_sigint_guard_raises_at_once_in_python_code_and_restores_the_handler():
    ran = []
    with pytest.raises(KeyboardInterrupt):
        with sigint_guard():
            assert signal.getsignal(signal.SIGINT) is not signal.default_int_handler
            _ctrl_c()
            time.sleep(1.0)
            ran.append("not reached")
    assert ran == []
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


_CALLBACK = """
def _numba_unpickle():
    kill()
    total = 0
    for i in range(20000):  # the handler runs here, inside the callback
        total += i
    return total
"""


def test_sigint_guard_lets_a_callback_from_compiled_code_finish_then_interrupts():
    scope = {"kill": _ctrl_c}
    exec(compile(_CALLBACK, "/site-packages/numba/core/serialize.py", "exec"), scope)
    got = []
    with pytest.raises(KeyboardInterrupt):
        with sigint_guard():
            got.append(scope["_numba_unpickle"]())
            time.sleep(2.0)  # re-delivered 10 ms later, in ordinary Python code
            got.append("not reached")
    assert got == [sum(range(20000))]
