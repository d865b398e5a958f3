"""Sphinx configuration of the fundamental documentation site (built by ``docs/build.py``)."""

from fundamental.version import __version__

project = "fundamental"
author = "the fundamental developers"
release = version = __version__
root_doc = "index"

extensions = ["myst_nb", "sphinx.ext.autodoc", "sphinx.ext.napoleon", "sphinx.ext.mathjax"]
myst_enable_extensions = ["dollarmath", "amsmath"]
exclude_patterns = ["_build", "README.md", "build.py", "**.ipynb_checkpoints"]

# the notebooks ship without outputs: every build runs them, and an error fails the build
nb_execution_mode = "force"
nb_execution_timeout = 600
nb_execution_raise_on_error = True
nb_execution_show_tb = True

autodoc_default_options = {"members": True, "show-inheritance": False}
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # the Google-style Args sections say what each argument is
napoleon_google_docstring = True
napoleon_numpy_docstring = False


def _gallery() -> str:
    """docs/gallery.py, a Sphinx extension of its own (Sphinx does not put this folder on the path)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    return "gallery"


# the gallery (docs/gallery.md): every figure the commands write, drawn as the build starts; its
# figures and their page go to _gallery/, which gallery.md includes (not a page of its own)
extensions.append(_gallery())
exclude_patterns.append("_gallery")

html_theme = "furo"
html_title = f"fundamental {__version__}"
