from glob import glob

from setuptools import find_packages, setup

package_name = "archie_gait"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["config/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="Archie developers",
    maintainer_email="archie-dev@example.com",
    description="Archie gait generation: footsteps, ZMP preview control (Kajita 2003), swing feet, IK, gait node.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "gait_node = archie_gait.gait_node:main",
        ],
    },
)
