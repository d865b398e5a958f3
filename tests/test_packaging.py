"""What ``pip install .`` ships: every package of the source tree, and every data file the code
reads (a package missing from pyproject.toml's list imports from the source tree in the tests and
fails only once installed)."""

import pkgutil
import re
from pathlib import Path

import codegen
import fundamental

ROOT = Path(__file__).resolve().parents[1]


def listed() -> set:
    """The names in [tool.setuptools] packages (read as text: tomllib is Python 3.11's)."""
    text = (ROOT / "pyproject.toml").read_text()
    block = re.search(r"^packages = \[(.*?)\]", text, flags=re.S | re.M).group(1)
    return set(re.findall(r'"([^"]+)"', block))


def test_every_package_is_listed():
    found = {"fundamental", "codegen"}
    for pkg, prefix in ((fundamental, "fundamental."), (codegen, "codegen.")):
        found |= {m.name for m in pkgutil.walk_packages(pkg.__path__, prefix) if m.ispkg}
    assert found - listed() == set(), "add these packages to [tool.setuptools] packages"
