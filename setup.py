"""The package list and package data for setuptools (the rest is in pyproject.toml): the
top-level static/ directory ships inside the wheel as `app/static`, where `app.settings` finds it
once installed, and the preset scenario files as `hilare_core/scenarios/*.json`, and the
scene page's keyboard script as `app/scene/keys.js`."""

from setuptools import find_packages, setup

setup(
    packages=[*find_packages(include=["hilare_core*", "app*"]), "app.static"],
    package_dir={"app.static": "static"},
    package_data={
        "app.static": ["*.html", "*.css", "*.js", "screenshots/*.png"],
        "hilare_core.scenarios": ["*.json"],
        "app.scene": ["*.js"],
    },
)
