from glob import glob

from setuptools import find_packages, setup

package_name = "road_profile"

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
    description="Roads (step, sine, ramp-step-ramp, bump, chirp, multisine, ISO 8608, CSV file; a Baja course's "
                "jump, log, whoops, pothole and drop), their registry and the road node.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": ["road_node = road_profile.road_node:main"],
        # The built-in roads: a road is its class and one line here (road_profile.roads).
        "quartercar.roads": [
            "step = road_profile.profiles:Step",
            "sine = road_profile.profiles:Sine",
            "ramp-step-ramp = road_profile.profiles:RampStepRamp",
            "bump = road_profile.profiles:Bump",
            "chirp = road_profile.chirp:Chirp",
            "multisine = road_profile.chirp:Multisine",
            "iso8608 = road_profile.iso8608:Iso8608",
            "file = road_profile.road_file:FileRoad",
            # A Baja SAE course (road_profile.baja).
            "jump = road_profile.baja:Jump",
            "log = road_profile.baja:Log",
            "whoops = road_profile.baja:Whoops",
            "pothole = road_profile.baja:Pothole",
            "drop = road_profile.baja:Drop",
        ],
    },
)
