"""Python package of kinect_vo (kinect_vo_tools); catkin_python_setup() in CMakeLists.txt uses it.

The kinect_vo_evaluate script is installed by catkin_install_python() in CMake, not from here.
"""

from setuptools import setup

from catkin_pkg.python_setup import generate_distutils_setup

setup(**generate_distutils_setup(packages=["kinect_vo_tools"], package_dir={"": "src"}))
