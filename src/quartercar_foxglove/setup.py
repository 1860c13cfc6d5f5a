from glob import glob

from setuptools import find_packages, setup

package_name = "quartercar_foxglove"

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
    description="Live view in Foxglove: a WebSocket bridge node (foxglove-sdk) for the loop's topics and parameters.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "bridge_node = quartercar_foxglove.bridge_node:main",
        ],
    },
)
