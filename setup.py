"""Installs the handover library (src/handover) for catkin_python_setup()."""

from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import setup

setup(**generate_distutils_setup(packages=["handover"], package_dir={"": "src"}))
