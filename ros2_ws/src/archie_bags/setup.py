from glob import glob

from setuptools import find_packages, setup

package_name = "archie_bags"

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
    description="rosbag2 recording, replay and bag info for the Archie suite (rosbags; mcap and sqlite3).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "recorder_node = archie_bags.recorder_node:main",
            "replay_node = archie_bags.replay_node:main",
            "archie_bag_info = archie_bags.info:main",
        ],
    },
)
