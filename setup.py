# Generated-setup for catkin: installs the Python packages under src/ (do not run directly;
# catkin_python_setup() in CMakeLists.txt calls it).
from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import setup

setup(**generate_distutils_setup(
    packages=["leela_docking", "leela_docking.sim", "leela_docking.ros"],
    package_dir={"": "src"},
))
