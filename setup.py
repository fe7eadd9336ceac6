from glob import glob

from setuptools import find_packages, setup

package_name = "irf_gait_ros"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(include=["irf_gait_ros", "irf_gait_ros.*", "sim_bridge", "sim_bridge.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml") + glob("config/*.rviz")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="irf_gait_ros maintainers",
    maintainer_email="maintainers@irf-gait.org",
    description="Turning-walk generation in the involute reference frame, with a PyBullet bridge.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "irf_planner = irf_gait_ros.ros.planner_node:main",
            "irf_sim_bridge = sim_bridge.bridge_node:main",
            "irf_state_estimator = irf_gait_ros.ros.estimator_node:main",
            "irf_robot_stack = irf_gait_ros.ros.robot_stack:main",
            "irf-gait = irf_gait_ros.tools.cli:main",
        ],
    },
)
