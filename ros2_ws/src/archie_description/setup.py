from glob import glob

from setuptools import find_packages, setup

package_name = "archie_description"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["config/*.yaml", "urdf/*.urdf"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob(package_name + "/config/*.yaml")),
        ("share/" + package_name + "/urdf", glob(package_name + "/urdf/*.urdf")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="Archie developers",
    maintainer_email="archie-dev@example.com",
    description="Archie biped model: parameter file, generated URDF, DH kinematics.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "archie_model_summary = archie_description.summary:main",
            "archie_generate_urdf = archie_description.urdf:main",
        ],
    },
)
