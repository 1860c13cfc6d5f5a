from glob import glob

from setuptools import find_packages, setup

package_name = "quartercar_controller"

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
    description="Suspension controllers (PID, passive, skyhook, groundhook, hybrid, LQR), their registry and node.",
    license="Apache-2.0",
    entry_points={
        # One node hosts any registered controller; the executables preselect a built-in one.
        "console_scripts": [f"{name}_controller = quartercar_controller.controller_node:{name}_controller"
                            for name in ("passive", "p", "pi", "pid", "skyhook", "groundhook", "hybrid", "lqr")]
        + ["controller_node = quartercar_controller.controller_node:main"],
        "quartercar.controllers": [
            "passive = quartercar_controller.passive:PassiveController",
            "p = quartercar_controller.pid:PController",
            "pi = quartercar_controller.pid:PiController",
            "pid = quartercar_controller.pid:PidController",
            "report_pid = quartercar_controller.pid:ReportPidController",
            "skyhook = quartercar_controller.skyhook:SkyhookController",
            "groundhook = quartercar_controller.skyhook:GroundhookController",
            "hybrid = quartercar_controller.skyhook:HybridController",
            "lqr = quartercar_controller.lqr:Lqr",
        ],
    },
)
