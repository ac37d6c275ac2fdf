"""ament_python package setup for dct_mount_sim (also installs with plain pip)."""
from glob import glob

from setuptools import find_packages, setup

package_name = "dct_mount_sim"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={package_name: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/config/scenarios", glob("config/scenarios/*.yaml")),
        ("share/" + package_name + "/config/scenarios/base", glob("config/scenarios/base/*.yaml")),
        ("share/" + package_name + "/config/variants", glob("config/variants/*.yaml")),
        ("share/" + package_name + "/config/ros", glob("config/ros/*.yaml")),
        ("share/" + package_name + "/config/foxglove", glob("config/foxglove/*.json")),
        ("share/" + package_name + "/config/dds", glob("config/dds/*.xml")),
    ],
    install_requires=["numpy", "scipy", "PyYAML", "numba", "matplotlib", "mcap>=1.6,<2",
                      "rosbags>=0.11.9,<0.12"],
    extras_require={"dask": ["dask[distributed]"]},
    zip_safe=True,
    maintainer="dct_mount_sim developers",
    maintainer_email="dev@dct-mount-sim.invalid",
    description="DCT vehicle with a 6-DOF powertrain mount: physics, ROS 2 node set, studies.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "dct-mount-sim = dct_mount_sim.cli:main",
            # one per node, so `ros2 run dct_mount_sim NAME` works in a ROS 2 workspace
            "engine = dct_mount_sim.ros.nodes.engine_node:main",
            "driveline = dct_mount_sim.ros.nodes.driveline_node:main",
            "mount_vehicle = dct_mount_sim.ros.nodes.mount_vehicle_node:main",
            "shift_controller = dct_mount_sim.ros.nodes.shift_controller_node:main",
            "driver = dct_mount_sim.ros.nodes.driver_node:main",
            "sim_clock = dct_mount_sim.ros.nodes.sim_clock_node:main",
            "comfort = dct_mount_sim.ros.nodes.comfort_node:main",
            "recorder = dct_mount_sim.ros.recorder_node:main",
        ],
    },
)
