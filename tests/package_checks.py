"""Checks of one colcon package against what it says of itself: its manifest names every package
it imports, and every console script it installs resolves. Shared by each package's own ``test/``
(what ``colcon test`` runs) and by the suite (``tests/test_workspace.py``).

A ROS user installs a package's dependencies from its ``package.xml`` (rosdep) and colcon builds
in the order the manifests give: an import the manifest does not name works here, where
everything is installed, and fails there."""

from __future__ import annotations

import ast
import importlib
import pathlib
import re
import sys

# Imports whose rosdep key (rosdistro's rosdep/python.yaml) the manifest names.
ROSDEP_KEYS = {
    'numpy': 'python3-numpy',
    'scipy': 'python3-scipy',
    'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib',
}
# Imports rosdistro has no key for (checked against ros/rosdistro of 2026-08-22): installed from
# PyPI by requirements.txt, here by the distribution name it lists.
PIP_ONLY = {
    'casadi': 'casadi',
    'mcap': 'mcap',
    'mcap_ros2': 'mcap-ros2-support',
    'foxglove': 'foxglove-sdk',
    'lz4': 'lz4',
    'zstandard': 'zstandard',
    'distributed': 'distributed',
    'pyarrow': 'pyarrow',
}


def imported_modules(package_dir: pathlib.Path) -> dict[str, set[str]]:
    """The top-level modules the package's Python imports (at any depth of the code, lazy imports
    included), each with the files that import it; relative imports and the standard library left out."""
    name = package_dir.name
    found: dict[str, set[str]] = {}
    for path in sorted((package_dir / name).rglob('*.py')):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                modules = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                modules = [node.module]
            else:
                continue
            for module in modules:
                top = module.split('.')[0]
                if top != name and top not in sys.stdlib_module_names:
                    found.setdefault(top, set()).add(str(path.relative_to(package_dir)))
    return found


def manifest_dependencies(package_dir: pathlib.Path) -> set[str]:
    """What ``package.xml`` names as needed at run time (depend, exec_depend)."""
    from catkin_pkg.package import parse_package

    package = parse_package(str(package_dir / 'package.xml'))
    return {d.name for d in package.exec_depends}


def pip_requirements(requirements: pathlib.Path) -> set[str]:
    names = set()
    for line in requirements.read_text().splitlines():
        match = re.match(r'\s*([A-Za-z0-9][A-Za-z0-9._-]*)', line.split('#', 1)[0])
        if match:
            names.add(match.group(1).lower())
    return names


def undeclared_imports(package_dir: pathlib.Path, requirements: pathlib.Path) -> list[str]:
    """Each import the package cannot count on where it is installed, with why: a ROS package or a
    rosdep key its manifest does not name, a PyPI distribution requirements.txt does not list, or a
    module neither table knows."""
    from ament_index_python.packages import get_packages_with_prefixes

    ros_packages = set(get_packages_with_prefixes())
    declared = manifest_dependencies(package_dir)
    pip = pip_requirements(requirements)
    problems = []
    for module, files in sorted(imported_modules(package_dir).items()):
        where = ', '.join(sorted(files))
        if module in ros_packages or module.startswith('isac_'):
            if module not in declared:
                problems.append(f'{module} (imported by {where}) is not a dependency in package.xml')
        elif module in ROSDEP_KEYS:
            if ROSDEP_KEYS[module] not in declared:
                problems.append(f'{module} (imported by {where}): package.xml lacks {ROSDEP_KEYS[module]}')
        elif module in PIP_ONLY:
            if PIP_ONLY[module] not in pip:
                problems.append(f'{module} (imported by {where}): requirements.txt lacks {PIP_ONLY[module]}')
        else:
            problems.append(f'{module} (imported by {where}): neither a ROS package nor in ROSDEP_KEYS or PIP_ONLY')
    return problems


def console_scripts(package_dir: pathlib.Path) -> list[str]:
    """The ``name = module:function`` entries of setup.py's console_scripts (read, not run)."""
    tree = ast.parse((package_dir / 'setup.py').read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == 'entry_points':
            entry_points = ast.literal_eval(node.value)
            return list(entry_points.get('console_scripts', []))
    return []


def unresolved_entry_points(package_dir: pathlib.Path) -> list[str]:
    """Each console script whose module does not import or lacks its function (what ``ros2 run``
    would then fail on)."""
    problems = []
    for entry in console_scripts(package_dir):
        name, target = (part.strip() for part in entry.split('=', 1))
        module_name, _, function = target.partition(':')
        try:
            module = importlib.import_module(module_name)
        except Exception as exc:  # any failure to import is the finding
            problems.append(f'{name}: {module_name} does not import: {exc!r}')
            continue
        if not callable(getattr(module, function, None)):
            problems.append(f'{name}: {module_name} has no function {function}')
    return problems


def checks_for(package_dir: pathlib.Path):
    """The two checks as test functions of one package, for its ``test/`` file."""
    requirements = package_dir.parents[2] / 'requirements.txt'

    def test_the_manifest_names_every_package_it_imports() -> None:
        assert undeclared_imports(package_dir, requirements) == []

    def test_every_console_script_resolves() -> None:
        assert unresolved_entry_points(package_dir) == []

    return test_the_manifest_names_every_package_it_imports, test_every_console_script_resolves
