"""Package list for setuptools; everything else is in pyproject.toml.

The content folders (behaviours/, trees/, scenes/) become packages of the wheel only through
``package-dir`` mappings, which ``find_packages`` cannot see, so they are listed here.
"""

from setuptools import find_packages, setup

setup(
    packages=find_packages(include=["consistnav_bt", "consistnav_bt.*"])
    + ["consistnav_bt._content.behaviours", "consistnav_bt._content.trees",
       "consistnav_bt._content.scenes"],
)
