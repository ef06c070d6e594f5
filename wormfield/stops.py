"""SIGINT, SIGTERM and SIGHUP (the terminal closed, an ssh connection dropped): how a run,
the suite and a sweep stop, and the exit codes they give (128 + the signal's number, as
a shell reports it).

While a ``StopRequest`` block lasts the signal is only noted; the loop asks it between
steps. A run ends at its next record with its recording finished; the suite and sweeps
stop their workers and raise ``Stopped``, every row that had finished already on disk,
so that the same command resumes. A second SIGINT stops at once (KeyboardInterrupt).
"""

from __future__ import annotations

import signal
import threading

STOPPED = {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGHUP: 129}


class Stopped(Exception):
    """The suite or a sweep was stopped by ``signum``."""

    def __init__(self, signum: int):
        super().__init__(f"stopped by {signal.Signals(signum).name}")
        self.signum = signum

    @property
    def exit_code(self) -> int:
        return STOPPED[self.signum]


class StopRequest:
    """Notes SIGINT, SIGTERM and SIGHUP while the block lasts; ``stop()`` says whether one came.
    Outside the main thread (where Python cannot take signals) nothing is installed and
    it never asks to stop."""

    def __init__(self):
        self.signum, self._old = None, {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for s in STOPPED:
                self._old[s] = signal.signal(s, self._note)
        return self

    def __exit__(self, *exc):
        for s, handler in self._old.items():
            signal.signal(s, handler)
        return False

    def _note(self, signum, frame):
        if self.signum == signal.SIGINT and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.signum = signum

    def __call__(self) -> bool:
        return self.signum is not None

    def check(self) -> None:
        """Raise ``Stopped`` if a signal came."""
        if self.signum is not None:
            raise Stopped(self.signum)

    @property
    def name(self) -> str:
        return signal.Signals(self.signum).name


class StopNow(StopRequest):
    """SIGINT, SIGTERM and SIGHUP raise ``Stopped`` at once while the block lasts: for work with
    nothing to finish, only something to undo (a replay writing its file)."""

    def _note(self, signum, frame):
        raise Stopped(signum)
