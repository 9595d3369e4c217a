from glob import glob

from setuptools import find_packages, setup

package_name = "archie_sweep"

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
    description="Robustness sweeps of the Archie walk on Ray: the in-process closed-loop runner core, pushes, "
                "terrain and model mismatch grids, bisection, maps.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["archie_sweep = archie_sweep.sweep:main"]},
)
