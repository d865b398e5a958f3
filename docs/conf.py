"""Sphinx configuration of the fundamental documentation site (built by ``docs/build.py``)."""

import sys

from fundamental.version import __version__

project = "fundamental"
author = "the fundamental developers"
release = version = __version__
root_doc = "index"

extensions = ["myst_nb", "sphinx.ext.autodoc", "sphinx.ext.napoleon", "sphinx.ext.mathjax"]
myst_enable_extensions = ["dollarmath", "amsmath"]

# The formulas are typeset by MathJax 2 served from the site itself (docs/build.py copies Debian's
# libjs-mathjax into _static/mathjax), so that a reader offline sees mathematics, not raw TeX; never
# a CDN. Sphinx refuses a query string on a local file, so the combined configuration is named in
# the page's own MathJax.Hub.Config. CommonHTML (CHTML) output: the fastest of MathJax 2, with its
# TeX web fonts. myst-parser marks each page's top section tex2jax_ignore and its math elements
# with the classes below (myst_update_mathjax), which MathJax 2 reads from tex2jax.
html_static_path = ["_static"]
mathjax_path = "mathjax/MathJax.js"
mathjax2_config = {
    "config": ["TeX-AMS_CHTML.js"],
    "tex2jax": {"inlineMath": [["\\(", "\\)"]], "displayMath": [["\\[", "\\]"]], "processEscapes": False,
                "ignoreClass": "tex2jax_ignore|mathjax_ignore",
                "processClass": "tex2jax_process|mathjax_process|math|output_area"},
}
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


def _progress(app, docname, source):
    """One line on stderr per notebook as its execution starts: an executed build takes minutes."""
    if app.config.nb_execution_mode == "off" or app.env.doc2path(docname).suffix != ".ipynb":
        return
    notebooks = [d for d in app.env.found_docs if app.env.doc2path(d).suffix == ".ipynb"]
    _progress.count = getattr(_progress, "count", 0) + 1
    print(f"  executing {docname}.ipynb ({_progress.count} of {len(notebooks)})", file=sys.stderr, flush=True)


def _mathjax2_only(app):
    """myst-parser writes its MathJax 3/4 options (the classes above) into mathjax4_config; MathJax 2
    reads them from mathjax2_config, and a second window.MathJax object would only confuse it."""
    app.config.mathjax4_config = None


def setup(app):
    """The build's own hooks: progress per notebook, the one MathJax configuration."""
    app.connect("source-read", _progress)
    app.connect("builder-inited", _mathjax2_only, priority=900)  # after myst-parser's (500)
