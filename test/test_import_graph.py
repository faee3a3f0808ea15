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
The packages' import graph: no cycle, and the math never reaches rclpy.

Parsed with ``ast`` (nothing is imported), every import counted, including
those inside functions: a deferred import is still an edge.
"""
import ast
from functools import lru_cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ('input_shaper_ros', 'crane_sim')

#: Modules that must never import rclpy, directly or through the package:
#: shaper design, vibration, streaming, crane dynamics, rendering, tracking, analysis.
MATH_MODULES = (
    'input_shaper_ros.design_types', 'input_shaper_ros.closed_forms',
    'input_shaper_ros.amplitude_families', 'input_shaper_ros.band_optimiser',
    'input_shaper_ros.starting_guesses', 'input_shaper_ros.ei_humps',
    'input_shaper_ros.robust_designs', 'input_shaper_ros.shaper_registry',
    'input_shaper_ros.table_builder', 'input_shaper_ros.shapers', 'input_shaper_ros.vibration',
    'input_shaper_ros.streaming', 'input_shaper_ros.command_stream',
    'input_shaper_ros.shaper_params', 'input_shaper_ros.design_worker',
    'input_shaper_ros.design_cli', 'input_shaper_ros.figures', 'input_shaper_ros.node_processes',
    'input_shaper_ros.stamps', 'input_shaper_ros.parameter_table',
    'input_shaper_ros.design_requests', 'input_shaper_ros.design_queue',
    'input_shaper_ros.shaper_diagnostics', 'input_shaper_ros.tuning',
    'input_shaper_ros.trajectory_shaping', 'input_shaper_ros.trajectory_channel',
    'input_shaper_ros.trajectory_cdr',
    'crane_sim.dynamics', 'crane_sim.camera', 'crane_sim.tracker', 'crane_sim.analysis',
    'crane_sim.simclock', 'crane_sim.image_formats', 'crane_sim.lens',
    'crane_sim.marker_tracker', 'crane_sim.marker_scene', 'crane_sim.swing_gate',
)


def _module_name(path):
    parts = path.relative_to(ROOT).with_suffix('').parts
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def _imports(path, name):
    """Absolute names of every module `path` imports (package modules resolved)."""
    package = name if path.name == '__init__.py' else name.rpartition('.')[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split('.')
                base = base[:len(base) - (node.level - 1)]
                module = '.'.join(base + ([node.module] if node.module else []))
            else:
                module = node.module
            found.add(module)
            # `from . import vibration` names a module, not an attribute
            found.update(f'{module}.{alias.name}' for alias in node.names)
    return found


@lru_cache(maxsize=1)
def import_graph():
    """Return {module: set of package modules it imports} and {module: every import}."""
    files = {_module_name(p): p for package in PACKAGES for p in (ROOT / package).rglob('*.py')}
    everything = {name: _imports(path, name) for name, path in files.items()}
    graph = {name: {m for m in imports if m in files and m != name}
             for name, imports in everything.items()}
    return graph, everything


def _cycle(graph):
    """One import cycle as a list of modules, or None (depth-first search)."""
    state, stack = {}, []

    def visit(node):
        state[node] = 'open'
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 'open':
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        state[node] = 'done'
        stack.pop()
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_the_cycle_finder_finds_a_cycle():
    # the check itself can fail: a planted circle is reported
    assert _cycle({'a': {'b'}, 'b': {'c'}, 'c': {'a'}}) == ['a', 'b', 'c', 'a']
    assert _cycle({'a': {'b'}, 'b': set()}) is None


def test_the_packages_import_graph_has_no_cycle():
    graph, _ = import_graph()
    assert 'input_shaper_ros.shapers' in graph and graph['input_shaper_ros.shapers']
    assert _cycle(graph) is None, ' -> '.join(_cycle(graph))


def test_the_shared_types_are_a_leaf():
    graph, _ = import_graph()
    for leaf in ('input_shaper_ros.design_types', 'input_shaper_ros.closed_forms',
                 'input_shaper_ros.vibration'):
        assert graph[leaf] == set(), (leaf, graph[leaf])


@pytest.mark.parametrize('module', MATH_MODULES)
def test_math_modules_never_import_rclpy(module):
    graph, everything = import_graph()
    reached, todo = set(), [module]
    while todo:  # everything the module pulls in through the packages
        name = todo.pop()
        if name not in reached:
            reached.add(name)
            todo.extend(graph[name])
    ros = sorted(f'{name} imports {imp}' for name in reached for imp in everything[name]
                 if imp.split('.')[0] in ('rclpy', 'rosidl_runtime_py', 'launch_ros'))
    assert ros == []
