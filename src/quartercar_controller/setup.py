from glob import glob

from setuptools import find_packages, setup

package_name = "quartercar_controller"
NODE_MAIN = "quartercar_controller.controller_node:main"
# The built-in controllers, each declared here once: its executable and its label follow from this line.
CONTROLLERS = [
    "passive = quartercar_controller.passive:PassiveController",
    "p = quartercar_controller.pid:PController",
    "pi = quartercar_controller.pid:PiController",
    "pid = quartercar_controller.pid:PidController",
    "report_pid = quartercar_controller.pid:ReportPidController",
    "skyhook = quartercar_controller.skyhook:SkyhookController",
    "groundhook = quartercar_controller.skyhook:GroundhookController",
    "hybrid = quartercar_controller.skyhook:HybridController",
    "lqr = quartercar_controller.lqr:Lqr",
    "lq_preview = quartercar_controller.lq_preview:LqPreview",
    "mpc = quartercar_controller.mpc:Mpc",
]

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
    description="Suspension controllers (PID, passive, skyhook, groundhook, hybrid, LQR, LQ preview, MPC), "
                "their registry and node.",
    license="Apache-2.0",
    entry_points={
        "quartercar.controllers": CONTROLLERS,
        # One node hosts any registered controller; NAME_controller preselects NAME by its own name (built_in.py).
        "console_scripts": [f"{entry.partition('=')[0].strip()}_controller = {NODE_MAIN}" for entry in CONTROLLERS]
        + [f"controller_node = {NODE_MAIN}"],
    },
)
