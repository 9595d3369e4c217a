from glob import glob

from setuptools import find_packages, setup

package_name = "archie_viz"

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
    description="Seeing the robot: robot state publisher (transforms), Foxglove bridge, run video, archie_topic.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "archie_state_publisher = archie_viz.state_publisher_node:main",
            "archie_foxglove_bridge = archie_viz.foxglove_bridge:main",
            "archie_video = archie_viz.video:main",
            "archie_topic = archie_viz.topic_tool:main",
            "archie_tf_check = archie_viz.tf_check:main",
        ],
    },
)
