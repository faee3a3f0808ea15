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
How this project's nodes run: spin until SIGINT/SIGTERM, exit 0.

Also :func:`declare_table` and :func:`refuse_invalid_sets`, which give a
node the parameters of its :class:`~input_shaper_ros.parameter_table.ParameterTable`
(descriptors, checked start values, checked sets), and
:class:`ParameterHost`, which serves a node's parameter services on a
thread of their own, so the node itself can run under the EventsExecutor.
"""
import ctypes
import gc
import inspect
import math
import signal
import sys
import threading
import time

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
import rclpy
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.logging import LoggingSeverity
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_service import ParameterService
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from .design_worker import one_line


def spin_node(node_class, args=None, config_errors=(), name=None, run=None,
              events_executor=False):
    """
    Create `node_class()`, spin it, stop cleanly on SIGINT/SIGTERM; return the exit status.

    Parameters
    ----------
    node_class : callable
        Makes the node (after ``rclpy.init``). A ``close()`` method, if it
        has one, runs before ``destroy_node()``.
    args : list of str, optional
        Command-line arguments for ``rclpy.init``.
    config_errors : tuple of exception types
        Raised for bad start-up parameters: printed as one line, status 2.
    name : str, optional
        Prefix of that line (default: the class name).
    run : callable, optional
        ``run(node, executor)`` in place of ``executor.spin()`` (own main loops).
    events_executor : bool or callable
        Spin under rclpy's EventsExecutor instead of a SingleThreadedExecutor;
        a callable decides from the node, ``events_executor(node) -> bool``.

    """
    stop = []
    own_signals = run is None
    if own_signals:
        # Take the signals here and leave the loop first. rclpy 7.1.6's
        # EventsExecutor busy-loops once a signal has shut the context down
        # under it. Its SingleThreadedExecutor.spin() can miss the signal: it
        # was seen blocked in its untimed wait after rclpy's signal thread had
        # handled SIGTERM (seemingly woken before the context was shut down, so
        # it waited again); only another callback wakes it, and a sim-time
        # timer whose /clock has stopped never fires (hangs > 10 s).
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: stop.append(True))
    else:
        rclpy.init(args=args)      # rclpy's handlers shut the context down
    node = None
    try:
        node = node_class()
        use_events = events_executor(node) if callable(events_executor) else events_executor
        executor = EventsExecutor() if use_events else SingleThreadedExecutor()
        executor.add_node(node)
        # What exists now (modules, the node) lives as long as the process.
        # Frozen, it is out of the collector's sight: a full collection walks
        # only what came since, and no longer stops the stream for the ~50 ms
        # it takes over the ~64k objects of a shaper node.
        gc.collect()
        gc.freeze()
        if run is not None:
            run(node, executor)     # its loop checks rclpy.ok() at least every tick
        elif use_events:
            never = Future()
            while not stop:         # back in Python 4 times a second to see a signal
                executor.spin_until_future_complete(never, timeout_sec=0.25)
        else:
            while not stop:         # (the signal handler runs between two waits)
                executor.spin_once(timeout_sec=0.25)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except config_errors as exc:
        print(f'{name or node_class.__name__}: {exc}', file=sys.stderr)
        return 2
    except Exception:
        # SIGINT/SIGTERM shut the context down under us: mid start-up or
        # mid-publish (an RCLError), or mid-take, a RuntimeError ("Unable to
        # convert call argument") while rclpy's signal thread is still at it,
        # the context not yet down: a clean stop.
        if not (stop or shut_down_within(SHUTDOWN_GRACE_S)):
            raise
    finally:
        if node is not None:
            if hasattr(node, 'close'):
                node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


#: How long an exception in the spin waits for a signal's shutdown to show, s.
SHUTDOWN_GRACE_S = 2.0


def shut_down_within(timeout_s, context=None):
    """
    Return whether the context is shut down, or is within `timeout_s` seconds.

    A signal's shutdown runs on rclpy's signal thread: an executor woken by
    it can fail a take before the context reads as shut down.
    """
    deadline = time.monotonic() + timeout_s
    while rclpy.ok(context=context):
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.01)
    return True


#: Free heap glibc keeps before it gives memory back to the system, bytes.
TRIM_THRESHOLD = 32 * 1024 * 1024
_M_TRIM_THRESHOLD = -1          # glibc's mallopt parameter


def keep_freed_memory(threshold=TRIM_THRESHOLD):
    """
    Have glibc keep up to `threshold` bytes of freed heap instead of returning it at once.

    In a process that has loaded the ROS libraries, glibc hands back every
    freed block past 128 kB, so numpy's temporaries of a shaped trajectory
    (0.4-2 MB each) are faulted in again page by page on every one: about
    1,000 page faults and twice the CPU (3 -> 6 ms measured). Returns True
    if set (False off glibc).
    """
    try:
        return bool(ctypes.CDLL(None).mallopt(_M_TRIM_THRESHOLD, int(threshold)))
    except (OSError, AttributeError):
        return False


def parameter_descriptor(param, ints_as_doubles=False):
    """Return the rcl_interfaces ParameterDescriptor of a table row (:class:`Param`)."""
    fields = param.descriptor_fields(ints_as_doubles)
    floats, ints = fields.pop('floating_point_range'), fields.pop('integer_range')
    d = ParameterDescriptor(**fields)
    if floats is not None:
        d.floating_point_range = [FloatingPointRange(from_value=floats[0], to_value=floats[1])]
    if ints is not None:
        d.integer_range = [IntegerRange(from_value=ints[0], to_value=ints[1], step=1)]
    return d


def as_parameter(name, value, kind=None):
    """
    Return the rclpy Parameter of a checked value.

    Lists are double arrays ([] too), or string arrays for a row of `kind`
    ``string_array``.
    """
    if isinstance(value, list):
        array = Parameter.Type.STRING_ARRAY if kind == 'string_array' else \
            Parameter.Type.DOUBLE_ARRAY
        return Parameter(name, array, value)
    return Parameter(name, value=value)


def declare_table(node, table, check=None):
    """
    Declare every row of `table` on `node`; return ``{name: value}``.

    Start values (``-p``, ``--params-file``) are checked first, by
    `check` (default ``table.check``, same signature) with ``at_start``:
    a bad one raises ValueError with the one-line reason, before rclpy
    could end the start in a traceback; a checked value replaces the given
    one (an integer for a double becomes a float). A read-only row's start
    value is ignored.
    """
    check = check or table.check
    # rclpy holds -p / --params-file values here until each parameter is
    # declared (no public view before that).
    overrides = node._parameter_overrides
    for p in table:
        if p.name in overrides and not p.read_only:
            value, reason = check(p.name, overrides[p.name].value, at_start=True)
            if reason:
                raise ValueError(reason)
            overrides[p.name] = as_parameter(p.name, value, p.kind)
    for p in table:
        node.declare_parameter(p.name, p.default,
                               parameter_descriptor(p, table.ints_as_doubles),
                               ignore_override=p.read_only)
        if p.kind == 'string_array' and node.get_parameter(p.name).value == []:
            # rclpy types an empty default as a byte array; shown as strings.
            node._parameters[p.name] = Parameter(p.name, Parameter.Type.STRING_ARRAY, [])
    return {p.name: node.get_parameter(p.name).value for p in table}


def refuse_invalid_sets(node, table, apply=None):
    """
    Check every set of `node`'s parameters by `table`; refuse with the first reason.

    rclpy has applied the descriptors (types, ranges, read-only) before.
    `apply(values)` then gets the checked ``{name: value}`` of a valid set
    (rows of the table only); a ValueError it raises refuses the set with its
    message. The callback never raises; a refused set changes nothing.
    """
    def on_set(params):
        try:
            current = {p.name: node.get_parameter(p.name).value for p in table}
            values = {}
            for q in params:
                value, reason = table.check(q.name, q.value, current)
                if reason:
                    return SetParametersResult(successful=False, reason=reason)
                if q.name in table:
                    values[q.name] = value
            if apply is not None:
                apply(values)
            return SetParametersResult(successful=True)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=one_line(exc))
        except Exception as exc:
            return SetParametersResult(
                successful=False, reason=f'internal error: {type(exc).__name__}: {one_line(exc)}')

    node.add_on_set_parameters_callback(on_set)
    return on_set


def log_line(logger, severity, message):
    """
    Log `message` at `severity` through rcutils (console, /rosout), cheaply.

    rclpy's ``RcutilsLogger.log`` finds its caller with ``inspect`` on every
    call, even a throttled one: 0.2-0.9 ms of file stats here, held on the
    GIL the output stream needs. This hands the line to rcutils directly
    (the caller shown is this function).
    """
    if not logger.is_enabled_for(severity):
        return
    try:
        _rclpy.rclpy_logging_rcutils_log(LoggingSeverity(severity), logger.name, message,
                                         'log_line', __file__, 0)
    except AttributeError:          # another rclpy: its own path
        logger.log(message, severity)


class Throttled:
    """At most one line per `period_s` (monotonic) for each key, via :func:`log_line`."""

    def __init__(self, logger, period_s=1.0):
        self._logger, self._period = logger, period_s
        self._last = {}

    def warn(self, key, message):
        now = time.monotonic()
        if now - self._last.get(key, -math.inf) >= self._period:
            self._last[key] = now
            log_line(self._logger, LoggingSeverity.WARN, message)


class _HostNode(Node):
    # Reentrant: a set_parameters coroutine awaiting a design must not hold
    # the other services; with one thread they still run one at a time.
    def __init__(self, *args, **kwargs):
        self._group = ReentrantCallbackGroup()
        super().__init__(*args, **kwargs)

    @property
    def default_callback_group(self):
        return self._group


class _ServedNode:
    """`node` as rclpy's ParameterService sees it, with services created on `host`."""

    def __init__(self, node, host):
        self._node, self._host = node, host

    def create_service(self, *args, **kwargs):
        return self._host.create_service(*args, **kwargs)

    def __getattr__(self, name):
        return getattr(self._node, name)


class ParameterHost:
    """
    Serves `node`'s six parameter services from a hidden helper node on its own thread.

    rclpy's EventsExecutor (C++) costs a quarter of the SingleThreadedExecutor's
    CPU per callback, but in rclpy 7.1.6 (the Jazzy wheels) it cannot await
    in a service callback, which a parameter set that designs a shaper must.
    So `node` (made with ``start_parameter_services=False``) runs under the
    EventsExecutor, and ``<node>/get_parameters``, ``set_parameters``, ...
    are rclpy's own handlers on a helper node ``_<name>_parameters`` in the
    same namespace, spun by a SingleThreadedExecutor on a daemon thread. The
    handlers act on `node`'s parameters, so ``ros2 param`` works unchanged.

    Parameters
    ----------
    node : rclpy.node.Node
        The node whose parameters are served.
    set_parameters, set_parameters_atomically : coroutine functions, optional
        ``(request, response) -> response`` in place of rclpy's handlers.

    The services answer from :meth:`start` on. Every service answers
    whatever happens: an exception escaping a handler
    (rclpy's or the node's) is logged and answered as a refusal with its
    one-line reason, and the thread spins on; an exception that escaped a
    callback would otherwise end the spin, and no service would answer again.

    """

    def __init__(self, node, set_parameters=None, set_parameters_atomically=None):
        self.node = _HostNode(f'_{node.get_name()}_parameters', namespace=node.get_namespace(),
                              context=node.context, use_global_arguments=False,
                              start_parameter_services=False, enable_rosout=False)
        self._served = _ServedNode(node, self.node)      # ParameterService keeps a weakref
        ParameterService(self._served)
        handlers = {'/set_parameters': set_parameters,
                    '/set_parameters_atomically': set_parameters_atomically}
        for srv in self.node.services:
            for suffix, handler in handlers.items():
                if handler is not None and srv.service_name.endswith(suffix):
                    srv.callback = handler
            srv.callback = _answering(srv.callback, node.get_logger())
        self.executor = SingleThreadedExecutor(context=node.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, name='parameter_services',
                                        daemon=True)

    def start(self):
        """Start serving: once the node is whole, since a request may come at once."""
        self._thread.start()

    def _spin(self):
        while True:
            try:
                self.executor.spin()
                return
            except (ExternalShutdownException, KeyboardInterrupt):
                return
            except Exception as exc:        # not from a handler (they answer): spin on
                if not self.node.context.ok():
                    return
                log_line(self.node.get_logger(), LoggingSeverity.ERROR,
                         f'parameter services: {one_line(exc)}')
                time.sleep(0.01)            # (never a busy loop of errors)

    def close(self):
        """Stop serving and destroy the helper node."""
        self.executor.shutdown(timeout_sec=1.0)
        if self._thread.ident is not None:      # started
            self._thread.join(timeout=2.0)
        self.node.destroy_node()


def _answering(handler, logger):
    """Wrap `handler` (plain or coroutine) to never raise: an exception becomes a refusal."""
    def refuse(request, response, exc):
        reason = f'internal error: {type(exc).__name__}: {one_line(exc)}'
        log_line(logger, LoggingSeverity.ERROR, f'{reason} (request answered as refused)')
        response = type(response)()          # the handler may have half filled it
        if hasattr(response, 'results'):     # set_parameters: one result per parameter
            response.results = [SetParametersResult(successful=False, reason=reason)
                                for _ in request.parameters]
        elif isinstance(getattr(response, 'result', None), SetParametersResult):
            response.result = SetParametersResult(successful=False, reason=reason)
        return response

    if inspect.iscoroutinefunction(handler):
        async def serve(request, response):
            try:
                return await handler(request, response)
            except Exception as exc:
                return refuse(request, response, exc)
    else:
        def serve(request, response):
            try:
                return handler(request, response)
            except Exception as exc:
                return refuse(request, response, exc)
    return serve
