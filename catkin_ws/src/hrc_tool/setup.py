# Used by catkin_python_setup() only; do not run directly.
from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import setup

setup(**generate_distutils_setup(packages=["hrc_tool", "hrc_tool.ros", "hrc_tool.sim"], package_dir={"": "src"}))
