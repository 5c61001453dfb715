"""Package mapping for secact (metadata lives in pyproject.toml).

The framework lives in ``framework/`` and imports as ``secact``; the builtin plugins live in
``plugins/<name>/`` and import as ``secact.plugins.<name>``. Nothing called ``framework`` or
``plugins`` is installed into site-packages.
"""
from setuptools import find_packages, setup

packages = ["secact"] + [f"secact.{p}" for p in find_packages("framework")]
packages += ["secact.plugins"] + [f"secact.plugins.{p}" for p in find_packages("plugins")]

setup(packages=packages, package_dir={"secact": "framework", "secact.plugins": "plugins"})
