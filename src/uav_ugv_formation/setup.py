"""ament_python package uav_ugv_formation.

Executables go to lib/uav_ugv_formation (so ``ros2 run uav_ugv_formation X``
finds them); the same entry points are listed as console scripts.
"""
from glob import glob

from setuptools import find_packages, setup

package_name = "uav_ugv_formation"

# (executable name, module:function). ``ros2 run uav_ugv_formation <name>``.
ENTRY_POINTS = [
    # batch simulator (no ROS)
    ("simulate", "uav_ugv_formation.cli.simulate:main"),
    ("uav-ugv-sim", "uav_ugv_formation.cli.simulate:main"),
    # nodes of the graph
    ("quadrotor_leader", "uav_ugv_formation.nodes.quadrotor_leader:main"),
    ("efd_shape_broadcaster", "uav_ugv_formation.nodes.efd_shape_broadcaster:main"),
    ("formation_controller", "uav_ugv_formation.nodes.formation_controller:main"),
    ("torque_controller", "uav_ugv_formation.nodes.torque_controller:main"),
    ("ugv_plant", "uav_ugv_formation.nodes.ugv_plant:main"),
    ("robotino_bridge", "uav_ugv_formation.nodes.robotino_bridge:main"),
    ("robotino_emulator", "uav_ugv_formation.drivers.robotino_emulator:main"),   # emulated robots (REST)
    ("robotino_loop", "uav_ugv_formation.cli.robotino_loop:main"),   # Sec. 7.2 through bridges and robots
    ("formation_visualizer", "uav_ugv_formation.nodes.formation_visualizer:main"),   # /tf, markers
    ("foxglove_bridge", "uav_ugv_formation.nodes.foxglove_bridge:main"),             # live view (ws://)
    ("composed", "uav_ugv_formation.nodes.composed:main"),   # several nodes in one process
    # data: recording, replay, report
    ("recorder", "uav_ugv_formation.bag.recorder:main"),
    ("replay", "uav_ugv_formation.bag.replay:main"),
    ("report", "uav_ugv_formation.bag.report:main"),
    ("reindex", "uav_ugv_formation.bag.reindex:main"),
    ("uav-ugv-report", "uav_ugv_formation.bag.report:main"),
    ("render_scene", "uav_ugv_formation.bag.scene:main"),    # the Foxglove layout of a bag, as a PNG
]

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml") + glob("config/*.csv")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="uav_ugv_formation maintainers",
    maintainer_email="maintainers@uav-ugv-formation.invalid",
    description="Quadrotor-led time-varying formation tracking of nonholonomic UGVs.",
    license="Apache-2.0",
    entry_points={"console_scripts": [f"{name} = {target}" for name, target in ENTRY_POINTS]},
)
