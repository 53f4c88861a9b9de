"""The package list, which pyproject.toml cannot say: service/ is installed as pkmcheck_service.

Everything else about the distribution is in pyproject.toml.
"""

from setuptools import find_packages, setup

setup(
    packages=[
        *find_packages("src"),
        "pkmcheck.kinematics.presets",  # data only (the zone presets): no __init__.py
        "pkmcheck_service",
        *(f"pkmcheck_service.{name}" for name in find_packages("service")),
        "pkmcheck_service.static",  # data only (the page)
    ],
)
