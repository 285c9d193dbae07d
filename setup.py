import os

from setuptools import find_packages, setup

# runs before the package is installed, so not imported from it: collabots_ros/config_paths.PACKAGE says the same
PACKAGE = "collabots_ros"


def share_tree(top: str) -> list[tuple[str, list[str]]]:
    """Every file under top/ (any depth) to share/<pkg>/top/..., as (install dir, files) pairs."""
    pairs = []
    for d, dirs, files in os.walk(top):
        dirs[:] = sorted(x for x in dirs if x != "__pycache__")
        keep = sorted(os.path.join(d, f) for f in files if not f.endswith(".pyc"))
        if keep:
            pairs.append((os.path.join("share", PACKAGE, d), keep))
    return pairs


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        *share_tree("config"),
        *share_tree("launch"),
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
