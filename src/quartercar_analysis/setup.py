from glob import glob

from setuptools import find_packages, setup

package_name = "quartercar_analysis"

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
    description="Metrics, loop characteristics and reports for quartercar runs (no ROS imports).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [],
        # The built-in metrics: a metric is its function and one line here (quartercar_analysis.run).
        "quartercar.metrics": [
            "motion = quartercar_analysis.recording_metrics:motion",
            "run_length = quartercar_analysis.recording_metrics:run_length",
            "timing = quartercar_analysis.recording_metrics:timing",
            "topics = quartercar_analysis.recording_metrics:topics",
            "controller = quartercar_analysis.controller_metrics:controller",
        ],
    },
)
