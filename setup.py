# Generated-setup for catkin: installs the Python packages under src/ (do not run directly;
# catkin_python_setup() in CMakeLists.txt calls it).
from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import find_packages, setup

setup(**generate_distutils_setup(
    packages=find_packages("src"),          # every subpackage (sim, ros, site, analysis, ...)
    package_dir={"": "src"},
))
