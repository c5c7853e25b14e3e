"""ament_python package mtaps_ros: installs like colcon does, scripts in lib/mtaps_ros (see setup.cfg)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "mtaps_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*", "bench"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/config/maps", glob("config/maps/*.yaml")),
        (f"share/{PACKAGE}/config/experiments", glob("config/experiments/*.yaml")),
        (f"share/{PACKAGE}/config/sessions", glob("config/sessions/*.yaml")),
        (f"share/{PACKAGE}/msg_schemas/msg", glob("msg_schemas/msg/*.msg")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="mtaps_ros developers",
    description="DM-TAPS multi-teacher interactive RL as ROS 2 nodes, with MCAP recording and scoring.",
    license="MIT",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "mtaps = mtaps_ros.cli:main",
            "env_node = mtaps_ros.nodes.env_node:main",
            "learner_node = mtaps_ros.nodes.learner_node:main",
            "oracle_teacher = mtaps_ros.nodes.oracle_teacher:main",
            "human_teacher = mtaps_ros.nodes.human_teacher:main",
            "recorder = mtaps_ros.nodes.recorder:main",
        ],
    },
)
