"""The package's version, read once from its installed metadata
(pyproject.toml's, the one place it is written). A module of its own so
that modules inside the package read it without importing the package."""

from importlib.metadata import version as _version

__version__ = _version("granstab")
