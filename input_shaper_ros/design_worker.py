# Copyright 2026 The input_shaper_ros Authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Design shapers off the streaming path: in a separate process, with a timeout.

The robust designs (UM, SNA, SI) are numerical optimisations taking tens of
milliseconds to seconds of pure-Python work. Run in a thread of the node's
process they would hold the GIL and delay the output stream by up to the
interpreter's switch interval at every switch; a worker *process* (spawned,
not forked: the node's process has DDS threads) shares nothing with the
stream. Closed-form designs are computed inline: they take microseconds.

No ROS here.
"""
import concurrent.futures
import multiprocessing
import os
import signal
import threading

from . import shapers
from .design_requests import is_cheap

__all__ = ['DesignWorker', 'design_product', 'one_line']


def design_product(request):
    """
    Return the Shaper of a DesignRequest, or of a ShaperRequest: its factors' designs convolved.

    Raises
    ------
    ShaperDesignError
        A factor cannot be designed; the reason names it (``shaper.mode2.*: ...``).

    """
    if isinstance(request, shapers.DesignRequest):
        return shapers.design(request)
    product = None
    for names, factor in request.factors:
        try:
            shaper = shapers.design(factor)
        except shapers.ShaperDesignError as exc:
            raise shapers.ShaperDesignError(f'{names}: {one_line(exc)}') from None
        product = shaper if product is None else product.convolve(shaper)   # multi-mode
    return product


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
            s = design_product(req)
            conn.send((True, (s.amplitudes.tolist(), s.times.tolist(), s.method,
                              s.frequency_hz, s.damping_ratio)))
        except Exception as exc:                    # report, never die on a bad design
            conn.send((False, one_line(exc)))


def one_line(exc):
    """Return the first line of `exc`'s message (its type's name if it has none)."""
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


class DesignWorker:
    """
    Designs shapers; expensive ones in a persistent worker process.

    :meth:`submit` returns at once with a ``concurrent.futures.Future``; one
    design runs at a time, and a request still waiting when a newer one
    arrives is superseded (its future fails with that reason). A design that
    takes longer than its timeout is refused and the worker restarted; so is
    the design in flight when the worker process dies (killed, crashed). A
    worker that dies while idle is restarted within half a second.

    Attributes
    ----------
    pid : int or None
        Process id of the worker process (None before it first starts).
    restarts : int
        How many times the worker process has been replaced.

    """

    def __init__(self, start_now=False):
        self._ctx = multiprocessing.get_context('spawn')
        self._cv = threading.Condition()
        self._pending = None           # (request, timeout, future) not started yet
        self._thread = None
        self._closed = False
        self._proc = None
        self._conn = None
        self.pid = None
        self.restarts = 0
        if start_now:
            # Spawn the process at once (from the worker thread), not at the
            # first robust design: a spawn is a fork of this whole process.
            self._start_thread()

    def _start_thread(self):
        self._thread = threading.Thread(target=self._run, name='shaper-design', daemon=True)
        self._thread.start()

    def submit(self, request, timeout=30.0):
        """
        Start designing `request`; a Future of the Shaper (or ShaperDesignError).

        `request` is a DesignRequest or a ShaperRequest (see :func:`design_product`).
        """
        future = concurrent.futures.Future()
        if is_cheap(request):  # closed forms (the registry's): microseconds, design here
            try:
                future.set_result(design_product(request))
            except shapers.ShaperDesignError as exc:
                future.set_exception(exc)
            return future
        with self._cv:
            if self._closed:
                future.set_exception(shapers.ShaperDesignError('the design worker is closed'))
                return future
            if self._pending is not None:
                self._pending[2].set_exception(
                    shapers.ShaperDesignError('superseded by a newer design request'))
            self._pending = (request, timeout, future)
            if self._thread is None:
                self._start_thread()
            self._cv.notify()
        return future

    def design(self, request, timeout=30.0):
        """
        Return the :class:`~input_shaper_ros.shapers.Shaper` for `request` (blocking).

        Raises
        ------
        ShaperDesignError
            The request cannot be designed (one-line reason), or timed out.

        """
        return self.submit(request, timeout).result()

    def close(self):
        """Stop the worker thread and process; fail a request still waiting."""
        with self._cv:
            self._closed = True
            if self._pending is not None:
                self._pending[2].set_exception(shapers.ShaperDesignError('shutting down'))
                self._pending = None
            self._cv.notify()
            thread = self._thread
        if thread is not None:
            thread.join(5.0)
        self._stop()

    def _run(self):
        try:
            self._start()
        except Exception:           # retried at the first design, which reports it
            pass
        while True:
            with self._cv:
                while self._pending is None and not self._closed and not self._died():
                    self._cv.wait(0.5)
                if self._closed:
                    return
                job, self._pending = self._pending, None
                if job is not None:
                    job[2].set_running_or_notify_cancel()
            if job is None:             # the process died while idle: replace it now
                self._restart()
                continue
            request, timeout, future = job
            try:
                future.set_result(self._design_in_process(request, timeout))
            except shapers.ShaperDesignError as exc:
                future.set_exception(exc)
            except Exception as exc:        # a broken worker must not kill this thread
                future.set_exception(shapers.ShaperDesignError(one_line(exc)))

    def _design_in_process(self, request, timeout):
        self._start()
        try:
            self._conn.send(request)
            ready = self._conn.poll(timeout)
            reply = self._conn.recv() if ready else None
        except (EOFError, OSError):
            code = self._restart()
            how = f'killed by signal {-code}' if code is not None and code < 0 else f'exit {code}'
            raise shapers.ShaperDesignError(
                f'the design worker died during the {request.method} design ({how}); '
                'it has been restarted') from None
        if reply is None:
            self._restart()       # still optimising: kill it, start a fresh one
            raise shapers.ShaperDesignError(
                f'{request.method} design did not finish within {timeout:g} s')
        ok, payload = reply
        if not ok:
            raise shapers.ShaperDesignError(payload)
        amplitudes, times, method, frequency_hz, damping_ratio = payload
        return shapers.Shaper(amplitudes, times, method, frequency_hz, damping_ratio)

    def _died(self):
        return self._proc is not None and not self._proc.is_alive()

    def _restart(self):
        """Replace the worker process; return the old one's exit code."""
        code = self._stop()
        self.restarts += 1
        try:
            self._start()
        except Exception:           # retried at the next design, which reports it
            pass
        return code

    def _start(self):
        if self._proc is not None:
            if self._proc.is_alive():
                return
            self._stop()
            self.restarts += 1
        parent, child = self._ctx.Pipe()
        proc = self._ctx.Process(target=_serve, args=(child,), daemon=True, name='shaper-design')
        try:
            proc.start()
        finally:
            child.close()
        self._proc, self._conn, self.pid = proc, parent, proc.pid

    def _stop(self):
        """Stop the worker process (asked, then killed); return its exit code."""
        if self._proc is None:
            return None
        try:
            self._conn.send(None)
        except OSError:
            pass
        self._proc.join(0.5)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join(1.0)
        self._conn.close()
        code = self._proc.exitcode
        self._proc = self._conn = None
        return code
