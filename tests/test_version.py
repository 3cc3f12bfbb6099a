"""The package's version is the installed distribution's, written once (in pyproject.toml)."""

from importlib.metadata import version

import tether_env


def test_version_comes_from_the_package_metadata() -> None:
    assert tether_env.__version__ == version("tether-rl")
