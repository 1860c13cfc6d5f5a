from glob import glob

from setuptools import find_packages, setup

package_name = "quartercar"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml", *glob("README.md")]),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="quartercar maintainers",
    maintainer_email="maintainers@quartercar.dev",
    description="The Python API: quartercar.simulate() on any engine, quartercar.load() of a recording.",
    license="Apache-2.0",
    entry_points={"console_scripts": [], "pytest11": ["quartercar = quartercar.pytest_plugin"]},
)
