"""The layout's promise, held to the code: the core modules (mypy.ini's list, type-checked in CI)
import no rclpy, no ROS message package and no ROS tool, directly or through any module of ours
they import, so that the model, the inbox, the tracker and the planner run without ROS."""

from __future__ import annotations

import ast
import configparser
import pathlib

import pytest

pytestmark = pytest.mark.unit

ROOT = pathlib.Path(__file__).resolve().parents[1]
SRC = ROOT / 'ros_ws' / 'src'


def core_modules() -> list[pathlib.Path]:
    config = configparser.ConfigParser()
    config.read(ROOT / 'mypy.ini')
    return [ROOT / name.strip() for name in config['mypy']['files'].split(',') if name.strip()]


def _module_file(name: str) -> pathlib.Path | None:
    """The source file of one of our modules (isac_x.y), or None for anything else."""
    package, _, rest = name.partition('.')
    if not package.startswith('isac_'):
        return None
    base = SRC / package / package
    path = base.joinpath(*rest.split('.')).with_suffix('.py') if rest else base / '__init__.py'
    return path if path.is_file() else None


def imports_of(path: pathlib.Path) -> set[str]:
    """Every module name ``path`` imports, at any depth of its code (a lazy import counts)."""
    tree = ast.parse(path.read_text())
    package = path.parent.name
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: inside our own package
                base = package if node.module is None else f'{package}.{node.module}'
                names.add(base)
                names |= {f'{base}.{alias.name}' for alias in node.names}
            else:
                names.add(node.module)
                names |= {f'{node.module}.{alias.name}' for alias in node.names}
    return names


def reach(path: pathlib.Path) -> tuple[set[str], dict[str, str]]:
    """The outside modules ``path`` imports through ours, and for each the module of ours that imports it."""
    seen, todo, outside, via = set(), [path], set(), {}
    while todo:
        current = todo.pop()
        if current in seen:
            continue
        seen.add(current)
        for name in imports_of(current):
            ours = _module_file(name)
            if ours is not None:
                todo.append(ours)
            elif not name.startswith('isac_'):
                top = name.split('.')[0]
                outside.add(top)
                via.setdefault(top, str(current))
    return outside, via


def is_ros(top: str) -> bool:
    """rclpy and what needs it or a ROS build (message packages, launch, rosbag2). Not
    ament_index_python: pure Python, and world.py's one use of it (the installed scenario folder)
    falls back to the source tree's copy without it."""
    return (
        top in {'rclpy', 'launch', 'launch_ros', 'rosbag2_py'}
        or top.startswith(('rosidl', 'rmw'))
        or top.endswith(('_msgs', '_interfaces'))
    )


def test_the_core_list_names_real_modules():
    modules = core_modules()
    assert len(modules) >= 15 and all(path.is_file() for path in modules), modules


@pytest.mark.parametrize('path', core_modules(), ids=lambda p: p.name)
def test_a_core_module_imports_nothing_of_ros(path):
    outside, via = reach(path)
    ros = sorted(top for top in outside if is_ros(top))
    assert not ros, {top: via[top] for top in ros}


def test_the_check_sees_an_import_of_rclpy_in_a_function(tmp_path):
    """The check itself: a lazy ``import rclpy`` inside a function is found."""
    module = tmp_path / 'isac_x' / 'lazy.py'
    module.parent.mkdir()
    module.write_text('def f():\n    import rclpy.node\n    return rclpy\n')
    outside, _ = reach(module)
    assert 'rclpy' in outside
