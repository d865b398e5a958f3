"""The examples in the docstrings of the public API run and print what they say."""

import doctest
import importlib
import importlib.util
import pkgutil

import pytest

import fundamental

MODULES = sorted({m.name for m in pkgutil.walk_packages(fundamental.__path__, "fundamental.")
                  if not m.name.endswith("__main__")}
                 | {"fundamental"})


def with_examples():
    out = []
    for name in MODULES:
        module = importlib.import_module(name)
        if ">>>" in (importlib.util.find_spec(name).loader.get_source(name) or ""):
            out.append(module)
    return out


def test_some_modules_carry_examples():
    assert len(with_examples()) >= 4


@pytest.mark.parametrize("module", with_examples(), ids=lambda m: m.__name__)
def test_docstring_examples(module):
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0, result
