from glob import glob

from setuptools import find_packages, setup

PACKAGE = "scara_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*", "benchmarks"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", [*glob("config/*.yaml"), *glob("config/*.xml")]),
        (f"share/{PACKAGE}/urdf", glob("urdf/*.urdf")),
    ],
    package_data={"scara_ros.panel": ["static/*", "static/vendor/*"]},
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="scara_ros maintainers",
    maintainer_email="maintainers@users.noreply.github.com",
    description="Simulated AdeptThree SCARA arm for ROS 2 Jazzy.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "scara_ik_service = scara_ros.nodes.entry_points:scara_ik_service",
            "scara_jacobian = scara_ros.nodes.entry_points:scara_jacobian",
            "scara_joint_simulator = scara_ros.nodes.entry_points:scara_joint_simulator",
            "scara_fleet_simulator = scara_ros.nodes.entry_points:scara_fleet_simulator",
            "scara_paper = scara_ros.paper:main",
            "scara = scara_ros.cli:entry_point",
            "scara_keystore = scara_ros.keystore:main",
            "scara_panel = scara_ros.nodes.entry_points:scara_panel",
        ],
    },
)
