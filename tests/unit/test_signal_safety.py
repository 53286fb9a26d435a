"""Signals wait while the GL driver builds things, and are delivered right after."""

from __future__ import annotations

import signal
import threading

import pytest

from engine.signal_safety import signals_deferred


def test_a_ctrl_c_inside_the_block_is_raised_after_it():
    reached_end = False
    with pytest.raises(KeyboardInterrupt):
        with signals_deferred():
            # to this thread: a signal sent to the process may go to another of pytest's
            signal.pthread_kill(threading.get_ident(), signal.SIGINT)
            for _ in range(10_000):  # bytecodes run: a delivered signal would raise here
                pass
            reached_end = True
    assert reached_end, "the work inside the block was not interrupted"


def test_a_thread_started_inside_the_block_keeps_the_signals_blocked():
    """Driver threads made while a context is created never receive a Ctrl-C."""
    seen: list[set[int]] = []

    def record() -> None:
        seen.append(set(signal.pthread_sigmask(signal.SIG_BLOCK, ())))

    with signals_deferred():
        worker = threading.Thread(target=record)
        worker.start()
        worker.join()
    assert {signal.SIGINT, signal.SIGTERM} <= seen[0]
    assert signal.SIGINT not in signal.pthread_sigmask(signal.SIG_BLOCK, ())
