"""Jinja2 templates of ``templates/`` (installed as ``fundamental.templates``).

Strict undefined: a template that names a value the caller did not pass fails loudly
instead of rendering an empty string into a paper or a C file.
"""

from __future__ import annotations

import re
from functools import lru_cache
from importlib.resources import files
from pathlib import Path

import jinja2


def template_dir() -> Path:
    """``templates/`` beside the package in a source checkout (each checkout renders its own, an
    editable install or not), else the installed data package."""
    here = Path(__file__).resolve().parent.parent / "templates"
    if (here / "evaluator.c.j2").is_file() or any(here.glob("*.j2")):
        return here
    return Path(str(files("fundamental.templates")))


def comment(text) -> str:
    r"""Text made safe inside a C, shell or TeX comment: one line, and no ``*/`` or ``/*`` that
    would end (or nest) a C comment, so that user text (a path, a command) never becomes code.
    A trigraph (``??/`` is a backslash in ISO C, splicing the next line into the comment) is
    written ``?\?/``: the C compiles under -Werror (-Wtrigraphs) whatever the text."""
    s = "".join(ch if ch.isprintable() else " " for ch in str(text))
    while "*/" in s or "/*" in s:
        s = s.replace("*/", "* /").replace("/*", "/ *")
    return re.sub(r"\?\?(?=[=/'()!<>-])", "?\\\\?", s)


@lru_cache(maxsize=1)
def environment() -> jinja2.Environment:
    """The Jinja2 environment over the template folder (one per process); the filter
    ``comment`` makes user text safe inside comments."""
    env = _environment()
    env.filters["comment"] = comment
    return env


def _environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(template_dir())),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
        autoescape=False,
    )


def render(template: str, **context) -> str:
    """Render one template with the given values."""
    return environment().get_template(template).render(**context)
