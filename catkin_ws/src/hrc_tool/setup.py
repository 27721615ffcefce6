# Used by catkin_python_setup() only; do not run directly.
from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import setup

PACKAGES = [
    "hrc_common",  # the shared layer (also pip-installable on its own: src/pyproject.toml)
    "hrc_tool", "hrc_tool.tool", "hrc_tool.robot", "hrc_tool.human", "hrc_tool.sim", "hrc_tool.experiment", "hrc_tool.ros",
]
setup(**generate_distutils_setup(packages=PACKAGES, package_dir={"": "src"}))
