"""Design shapers off the streaming path: in a separate process, with a timeout.

The robust designs (UM, SNA, SI) are numerical optimisations taking tens of
milliseconds to seconds of pure-Python work. Run in a thread of the node's
process they would hold the GIL and delay the output stream by up to the
interpreter's switch interval at every switch; a worker *process* (spawned,
not forked: the node's process has DDS threads) shares nothing with the
stream. Closed-form designs are computed inline: they take microseconds.

No ROS here.
"""
import multiprocessing
import os
import signal
import threading

from . import shapers
from .shaper_params import is_cheap

__all__ = ['DesignWorker']


def _serve(conn):
    """Worker loop: receive DesignRequests, send back arrays or a reason."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # the parent decides when we stop
    try:
        os.nice(5)                                  # designs yield the CPU to the stream
    except OSError:
        pass
    while True:
        try:
            req = conn.recv()
        except (EOFError, OSError):
            return                                  # parent gone
        if req is None:
            return
        try:
            s = shapers.design(req)
            conn.send((True, (s.amplitudes.tolist(), s.times.tolist(), s.method,
                              s.frequency_hz, s.damping_ratio)))
        except Exception as exc:                    # report, never die on a bad design
            conn.send((False, _one_line(exc)))


def _one_line(exc):
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


class DesignWorker:
    """Designs shapers; expensive ones in a persistent worker process.

    Calls are serialised; a call blocks only its own thread. A design that
    takes longer than its timeout is refused and the worker is restarted.
    """

    def __init__(self):
        self._lock = threading.Lock()
        self._ctx = multiprocessing.get_context('spawn')
        self._proc = None
        self._conn = None

    def design(self, request, timeout=30.0):
        """The :class:`~input_shaper_ros.shapers.Shaper` for `request`.

        Raises
        ------
        ShaperDesignError
            The request cannot be designed (one-line reason), or timed out.
        """
        if is_cheap(request):
            return shapers.design(request)
        with self._lock:
            self._start()
            try:
                self._conn.send(request)
                ready = self._conn.poll(timeout)
                reply = self._conn.recv() if ready else None
            except (EOFError, OSError, BrokenPipeError):
                self._stop()
                raise shapers.ShaperDesignError('the design worker died') from None
            if reply is None:
                self._stop()     # it is still optimising: kill it, next call restarts
                raise shapers.ShaperDesignError(
                    f'{request.method} design did not finish within {timeout:g} s')
        ok, payload = reply
        if not ok:
            raise shapers.ShaperDesignError(payload)
        amplitudes, times, method, frequency_hz, damping_ratio = payload
        return shapers.Shaper(amplitudes, times, method, frequency_hz, damping_ratio)

    def close(self):
        """Stop the worker process, if any."""
        with self._lock:
            self._stop()

    def _start(self):
        if self._proc is not None and self._proc.is_alive():
            return
        parent, child = self._ctx.Pipe()
        self._proc = self._ctx.Process(target=_serve, args=(child,), daemon=True,
                                       name='shaper-design')
        self._proc.start()
        child.close()
        self._conn = parent

    def _stop(self):
        if self._proc is None:
            return
        try:
            self._conn.send(None)
        except (OSError, BrokenPipeError):
            pass
        self._proc.join(0.5)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join(1.0)
        self._conn.close()
        self._proc = self._conn = None
