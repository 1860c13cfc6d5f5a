from glob import glob

from setuptools import find_packages, setup

package_name = "quartercar_ros2cli"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml", *glob("README.md")]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="quartercar maintainers",
    maintainer_email="maintainers@quartercar.dev",
    description="The `ros2` command's node, topic, param, bag and run verbs, where ros2cli is not installed.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["ros2 = quartercar_ros2cli.main:main"]},
)
