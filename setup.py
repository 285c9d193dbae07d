from glob import glob

from setuptools import find_packages, setup

PACKAGE = "collabots_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/config/scenarios", glob("config/scenarios/*.yaml")),
        (f"share/{PACKAGE}/config/foxglove", glob("config/foxglove/*.json")),
        (f"share/{PACKAGE}/launch", glob("launch/*.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="collabots_ros maintainers",
    maintainer_email="maintainers@collabots.org",
    description="Collaborating swarm robots on ROS 2 (ACO, PSO, subsumption, perimeter formation, self-assembly)",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            f"robot = {PACKAGE}.nodes.robot:main",
            f"world = {PACKAGE}.nodes.world:main",
            f"swarm = {PACKAGE}.swarm:run_main",
            f"record = {PACKAGE}.nodes.recorder:main",
            f"replay = {PACKAGE}.nodes.replay:main",
            f"markers = {PACKAGE}.nodes.markers:main",
            f"collabots = {PACKAGE}.cli:main",
        ],
    },
)
