from glob import glob

from setuptools import find_packages, setup

package_name = "archie_sim"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="Archie developers",
    maintainer_email="archie-dev@example.com",
    description="Archie hardware stand-in: the robot in pybullet behind standard ROS topics, and the clock.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "sim_node = archie_sim.sim_node:main",
        ],
    },
)
