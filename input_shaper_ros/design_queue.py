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
The shaper node's design sets, one at a time and in order (no ROS).

A parameter set that needs a design takes a :meth:`DesignQueue.turn`; one
still waiting when a newer one arrives is superseded (its turn answers
False), so a burst of retunes designs the first and the last. The design
itself runs on the :class:`~input_shaper_ros.design_worker.DesignWorker`,
awaited, so the services' thread serves on meanwhile.
"""

__all__ = ['DesignQueue']


class DesignQueue:
    """
    Turns for design sets, and the awaited design.

    Parameters
    ----------
    worker : DesignWorker
        Designs a request: ``worker.submit(request, timeout)`` returns a
        concurrent future of the Shaper.
    new_future : callable
        Returns a new awaitable future with ``set_result`` (rclpy's, on the
        executor that runs the awaiting coroutines).
    changed : callable, optional
        Called after :attr:`designing` changes (a report is due).

    """

    def __init__(self, worker, new_future, changed=None):
        self._worker, self._new_future = worker, new_future
        self._changed = changed or (lambda: None)
        self._busy, self._waiting = False, []
        #: Method of the design running now, '' if none.
        self.designing = ''

    async def turn(self):
        """Wait for earlier design sets; False if a newer one came meanwhile."""
        if not self._busy:
            self._busy = True
            return True
        turn = self._new_future()
        self._waiting.append(turn)
        return await turn

    def release(self):
        """End a turn: hand it to the newest waiting set; the older ones are superseded."""
        if self._waiting:
            *older, newest = self._waiting
            self._waiting = []
            for f in older:
                f.set_result(False)
            newest.set_result(True)                             # stays busy: handed on
        else:
            self._busy = False

    async def design(self, request, timeout):
        """Return the Shaper of `request`, designed off this thread; ShaperDesignError."""
        self.designing = request.method
        self._changed()
        try:
            done = self._new_future()
            self._worker.submit(request, timeout).add_done_callback(done.set_result)
            return (await done).result()
        finally:
            self.designing = ''
            self._changed()
