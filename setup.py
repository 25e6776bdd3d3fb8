"""ament_python package qmacn_ros: the pure core (qmacn_ros/*) and the ROS 2 nodes (qmacn_ros/nodes)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "qmacn_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*"]),
    package_data={f"{PACKAGE}.quantum.native": ["*.c", "*.h"]},  # the kernel is compiled at first use
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", sorted(glob("config/*.yaml")) + sorted(glob("config/*.rviz"))),
        (f"share/{PACKAGE}/policies", sorted(glob("policies/*.pt"))),  # fleet.sh --policy trained
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="qmacn_ros maintainers",
    maintainer_email="maintainers@qmacn-ros.org",
    description="UAV fleet mobile access trained with quantum multi-agent actor-critic networks (QMACN).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            # ROS 2 executables: ros2 run qmacn_ros <name>
            "sim = qmacn_ros.nodes.sim_node:main",
            "agent = qmacn_ros.nodes.agent_node:main",
            "learner = qmacn_ros.nodes.learner_node:main",
            "recorder = qmacn_ros.nodes.recorder_node:main",
            "foxglove_bridge = qmacn_ros.nodes.foxglove_bridge:main",
            # tools (also on PATH after sourcing scripts/env.sh)
            "qmacn-env-info = qmacn_ros.experiments.env_info_cli:main",
            "qmacn-qasm = qmacn_ros.experiments.qasm_cli:main",
            "qmacn-hardware = qmacn_ros.experiments.hardware_cli:main",
            "qmacn-train = qmacn_ros.experiments.train_cli:main",
            "qmacn-experiment = qmacn_ros.experiments.experiment_cli:main",
            "qmacn-results = qmacn_ros.experiments.results_cli:main",
            "qmacn-analyze = qmacn_ros.bag.analyze:main",
            "qmacn-play = qmacn_ros.nodes.play:main",
            "qmacn-bag-repair = qmacn_ros.bag.repair:main",
            "qmacn-keys = qmacn_ros.tools.keys:main",
        ],
    },
)
