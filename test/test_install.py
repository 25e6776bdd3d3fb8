"""The colcon install resolves both packages through the ament index, as `ros2 run` would."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

ament_index_python = pytest.importorskip("ament_index_python", reason="needs ROS: run scripts/test.sh")

EXECUTABLES = ["sim", "agent", "learner", "recorder", "foxglove_bridge", "qmacn-train", "qmacn-experiment",
               "qmacn-bag-repair", "qmacn-analyze", "qmacn-play", "qmacn-env-info", "qmacn-qasm",
               "qmacn-keys", "qmacn-hardware", "qmacn-results"]


def test_ament_index_resolves_both_packages():
    for package in ("qmacn_ros", "qmacn_msgs"):
        prefix = Path(ament_index_python.get_package_prefix(package))
        assert prefix.is_dir(), package
        assert (prefix / "share" / package / "package.xml").is_file()


def test_share_holds_package_xml_configs_and_the_rviz_view():
    share = Path(ament_index_python.get_package_share_directory("qmacn_ros"))
    assert (share / "package.xml").read_text().count("<name>qmacn_ros</name>") == 1
    for pattern in ("*.yaml", "*.rviz"):  # the profiles and the RViz view (config/qmacn.rviz)
        installed = {p.name for p in (share / "config").glob(pattern)}
        in_repo = {p.name for p in (Path(__file__).parents[1] / "config").glob(pattern)}
        assert in_repo and installed == in_repo, pattern
    assert (share / "config" / "qmacn.rviz").read_text() == (Path(__file__).parents[1] / "config"
                                                              / "qmacn.rviz").read_text()


def test_every_console_script_of_setup_py_is_checked_here():
    setup_py = (Path(__file__).parents[1] / "setup.py").read_text()
    declared = re.findall(r'^\s*"([\w-]+) = qmacn_ros[\w.]*:\w+",', setup_py, re.MULTILINE)
    assert "qmacn-keys" in declared
    differ = sorted(set(declared) ^ set(EXECUTABLES))
    assert not differ, f"setup.py and EXECUTABLES differ in {differ}"


@pytest.mark.parametrize("exe", EXECUTABLES)
def test_ros2_run_executables_are_installed(exe):
    # `ros2 run qmacn_ros EXE` resolves <prefix>/lib/qmacn_ros/EXE (setup.cfg install_scripts)
    prefix = Path(ament_index_python.get_package_prefix("qmacn_ros"))
    path = prefix / "lib" / "qmacn_ros" / exe
    assert path.is_file() and os.access(path, os.X_OK), path
