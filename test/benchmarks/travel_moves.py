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
Print one move's travel with and without keep_travel, for retunes and stops soon after.

``PYTHONPATH=test .venv/bin/python -m benchmarks.travel_moves``: a 0.4 m/s
move from 0.1 s, a retune 0.3 or 1.5 s into it, a stop 0.2-5 s later; the
travel is the library stream's exact integral (test_travel's Run), the
"zero" column how long after the stop the output is zero for good.
"""
from test_travel import Run, unshaped

PAIRS = (('zv', 'zvd'), ('um_zv', 'um_zvd'), ('um_si', 'zv'), ('zv', 'um_si'))


def main():
    print(f'{"retune":>14} {"after":>5} {"stop":>5} {"commanded":>9} {"keep_travel":>17} '
          f'{"no correction":>17} {"debt":>8} {"zero":>6}')
    for first, second in PAIRS:
        for retune_after in (0.3, 1.5):
            for stop_after in (0.2, 1.0, 2.0, 5.0):
                at = 0.1 + retune_after
                inputs = [(0.1, 0.4), (at + stop_after, 0.0)]
                run = Run(first, inputs, [(at, second)])
                plain = Run(first, inputs, [(at, second)], keep_travel=False)
                commanded = unshaped(inputs)
                zero = max(x for x, y in zip(run.at, run.samples) if abs(y) > 1e-12)
                print(f'{first + "->" + second:>14} {retune_after:5.1f} {stop_after:5.1f} '
                      f'{commanded:9.3f} {run.travel:8.3f} ({run.travel - commanded:+.3f}) '
                      f'{plain.travel:8.3f} ({plain.travel - commanded:+.3f}) '
                      f'{run.debt:+8.4f} {zero - at - stop_after:6.2f}')


if __name__ == '__main__':
    main()
