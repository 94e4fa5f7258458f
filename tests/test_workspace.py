"""The colcon install has the layout that `ros2 run` relies on."""

from __future__ import annotations

import os
import pathlib
import subprocess

import pytest

from conftest import INSTALL, LIBRARY_PACKAGES, PACKAGES, TOP

pytestmark = pytest.mark.unit


@pytest.mark.parametrize('pkg', PACKAGES)
def test_install_layout_has_lib_dir_and_ament_marker(pkg):
    if pkg not in LIBRARY_PACKAGES:
        assert (INSTALL / pkg / 'lib' / pkg).is_dir()
    assert (INSTALL / pkg / 'share' / 'ament_index' / 'resource_index' / 'packages' / pkg).is_file()
    assert (INSTALL / pkg / 'share' / pkg / 'package.xml').is_file()


@pytest.mark.parametrize('pkg', PACKAGES)
def test_get_package_prefix_resolves_from_sourced_install(pkg):
    from ament_index_python.packages import get_package_prefix, get_package_share_directory

    assert pathlib.Path(get_package_prefix(pkg)).resolve() == (INSTALL / pkg).resolve()
    assert pathlib.Path(get_package_share_directory(pkg)).is_dir()


def test_message_packages_resolve_from_the_venv():
    from ament_index_python.packages import get_package_share_directory

    share = pathlib.Path(get_package_share_directory('sensor_msgs'))
    assert (share / 'msg' / 'PointCloud2.msg').is_file()


@pytest.mark.parametrize('pkg', PACKAGES)
def test_package_xml_is_valid_for_catkin_pkg(pkg):
    # colcon only treats a package as ros.ament_python when catkin_pkg accepts package.xml.
    from catkin_pkg.package import parse_package

    package = parse_package(str(TOP / 'ros_ws' / 'src' / pkg / 'package.xml'))
    package.validate()
    assert package.package_format == 3
    assert package.get_build_type() == 'ament_python'
    # The core (isac_common) and the experiments on the batch loop need no ROS client library;
    # every other package runs on rclpy.
    assert ('rclpy' in {d.name for d in package.exec_depends}) == (pkg not in {'isac_common', 'isac_experiments'})


@pytest.mark.process
def test_colcon_sees_every_package_as_ament_python():
    out = subprocess.run(['colcon', 'list'], cwd=TOP / 'ros_ws', capture_output=True, text=True, check=True).stdout
    types = dict((line.split()[0], line.split()[-1]) for line in out.splitlines() if line.strip())
    assert types == {pkg: '(ros.ament_python)' for pkg in PACKAGES}


@pytest.mark.process
def test_fresh_clone_builds_with_tracked_files_only(tmp_path):
    # What CI does from scratch, minus the pip download: clone what git tracks (HEAD plus the
    # working tree's tracked changes are not included, so this checks committed state), build.
    head = subprocess.run(['git', 'rev-parse', 'HEAD'], cwd=TOP, capture_output=True, text=True)
    if head.returncode != 0:
        pytest.skip('not a git checkout with commits')
    clone = tmp_path / 'clone'
    subprocess.run(['git', 'clone', '-q', str(TOP), str(clone)], check=True)
    env = dict(os.environ)
    subprocess.run(
        ['colcon', 'build', '--event-handlers', 'console_direct-'],
        cwd=clone / 'ros_ws',
        env=env,
        check=True,
        capture_output=True,
    )
    for pkg in PACKAGES:
        assert (clone / 'ros_ws' / 'install' / pkg / 'share' / pkg / 'package.xml').is_file()
        if pkg not in LIBRARY_PACKAGES:
            assert (clone / 'ros_ws' / 'install' / pkg / 'lib' / pkg).is_dir()
    assert (clone / 'requirements.txt').is_file() and (clone / 'Makefile').is_file()
    result = subprocess.run(['make', '-n', 'test'], cwd=clone, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


def test_launch_file_is_installed_and_compiles():
    # launch/launch_ros are not on PyPI, so the file cannot run here; it must at least be valid
    # Python and installed where `ros2 launch isac_bringup isac_uav.launch.py` looks.
    import py_compile

    path = INSTALL / 'isac_bringup' / 'share' / 'isac_bringup' / 'launch' / 'isac_uav.launch.py'
    py_compile.compile(str(path), doraise=True)
    assert 'generate_launch_description' in path.read_text()


@pytest.mark.parametrize(
    'pkg, exe',
    [
        ('isac_sensing', 'sensing_node'),
        ('isac_tracker', 'tracker_node'),
        ('isac_planner', 'planner_node'),
        ('isac_sim', 'sim_node'),
        ('isac_experiments', 'isac-reproduce'),
        ('isac_experiments', 'isac-sweep'),
        ('isac_bringup', 'run'),
        ('isac_bringup', 'record'),
        ('isac_bringup', 'replay'),
        ('isac_bringup', 'sros2-policy'),
        ('isac_bringup', 'foxglove_view'),
        ('isac_bringup', 'foxglove-mcap'),
    ],
)
def test_entry_points_are_installed_for_ros2_run(pkg, exe):
    path = INSTALL / pkg / 'lib' / pkg / exe
    assert path.is_file() and os.access(path, os.X_OK)


@pytest.mark.parametrize('pkg', PACKAGES)
def test_each_manifest_names_what_its_package_imports(pkg):
    # What each package's own test/ checks under colcon test, here in the suite too.
    from package_checks import undeclared_imports, unresolved_entry_points

    assert undeclared_imports(TOP / 'ros_ws' / 'src' / pkg, TOP / 'requirements.txt') == []
    assert unresolved_entry_points(TOP / 'ros_ws' / 'src' / pkg) == []


@pytest.mark.process
def test_the_commands_the_docs_name_are_on_the_environment_s_path():
    # make figures runs `scripts/isac-env isac-reproduce`: after isac-reproduce moved to
    # isac_experiments, a fresh clone found no such command (an old install kept a stale copy).
    tools = {'isac-reproduce': 'isac_experiments', 'isac-sweep': 'isac_experiments', 'run': 'isac_bringup'}
    tools.update({'record': 'isac_bringup', 'replay': 'isac_bringup'})
    for tool, pkg in tools.items():
        found = subprocess.run(
            [str(TOP / 'scripts' / 'isac-env'), 'which', tool], capture_output=True, text=True, timeout=60
        ).stdout.strip()
        assert pathlib.Path(found) == INSTALL / pkg / 'lib' / pkg / tool, (tool, found)
