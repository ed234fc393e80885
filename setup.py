# Installed by catkin (catkin_python_setup); do not run `python setup.py install` by hand.
from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import setup

setup_args = generate_distutils_setup(
    packages=[
        "social_active_perception",
        "social_active_perception.perception",
        "social_active_perception.sim",
        "social_active_perception.navigation",
        "social_active_perception.policy",
        "social_active_perception.learning",
        "social_active_perception.evaluation",
        "social_active_perception.ros",
    ],
    package_dir={"": "src"},
)
setup(**setup_args)
