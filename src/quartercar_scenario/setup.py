from glob import glob

from setuptools import find_packages, setup

package_name = "quartercar_scenario"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml", *glob("README.md")]),
        ("share/" + package_name + "/studies", glob("studies/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="quartercar maintainers",
    maintainer_email="maintainers@quartercar.dev",
    description="Scenarios and how they run: runner, composed container, offline runs, studies and sweeps.",
    license="Apache-2.0",
    entry_points={"console_scripts": []},
)
