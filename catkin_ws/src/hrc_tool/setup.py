# Used by catkin_python_setup() only; do not run directly.
from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import setup

# hrc_common (the shared layer, beside hrc_tool in src/) is not listed: it is its own pip distribution
# (src/pyproject.toml), installed editable by scripts/setup.sh. A catkin relay for it would put src/ first
# on sys.path and hide the devel space's hrc_tool.msg.
PACKAGES = [
    "hrc_tool", "hrc_tool.tool", "hrc_tool.baseline", "hrc_tool.robot", "hrc_tool.human", "hrc_tool.sim", "hrc_tool.experiment", "hrc_tool.ros",
]
setup(**generate_distutils_setup(packages=PACKAGES, package_dir={"": "src"}))
