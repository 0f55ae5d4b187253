"""The package list for setuptools (the rest is in pyproject.toml): the top-level static/
directory ships inside the wheel as `app/static`, where `app.settings` finds it once
installed."""

from setuptools import find_packages, setup

setup(
    packages=[*find_packages(include=["hilare_core*", "app*"]), "app.static"],
    package_dir={"app.static": "static"},
    package_data={"app.static": ["*.html", "*.css", "*.js", "screenshots/*.png"]},
)
