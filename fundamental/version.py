"""The toolkit's version, read once from the installed package's metadata (``pyproject.toml`` is
the one place it is written)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("fundamental")
except PackageNotFoundError:  # a source tree used without installing it
    __version__ = "0+unknown"
