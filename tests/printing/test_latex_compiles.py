"""Every LaTeX document the toolkit writes compiles with a real TeX engine, without errors and
without a line wider than the text: every grasp stack (with and without preload, planar and
spatial), every FLME variant, the humanoid with a box. `.ci/run` installs pdflatex from
Debian's packages when it is missing, so CI always compiles."""

import re
import shutil
import subprocess

import pytest
from golden import canonical, systems

from fundamental.printing import latex_document

PDFLATEX = shutil.which("pdflatex")
needs_tex = pytest.mark.skipif(PDFLATEX is None, reason="no TeX engine (.ci/run installs texlive)")


def compile_tex(tmp_path, name, text):
    (tmp_path / f"{name}.tex").write_text(text)
    r = subprocess.run([PDFLATEX, "-interaction=nonstopmode", "-halt-on-error", f"{name}.tex"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=300)
    log = (tmp_path / f"{name}.log").read_text(errors="replace")
    errors = [line for line in log.splitlines() if line.startswith("!")]
    overfull = re.findall(r"Overfull \\hbox \(([0-9.]+)pt too wide\)", log)
    return r.returncode, errors, [float(x) for x in overfull]


@needs_tex
@pytest.mark.parametrize("key", sorted(systems()))
def test_derivation_documents_compile_without_overfull_lines(key, tmp_path):
    cf = canonical(key)
    rc, errors, overfull = compile_tex(tmp_path, "derivation", latex_document(cf, f"fundamental derive {key} --latex x.tex"))
    assert rc == 0 and not errors, errors
    assert not overfull, f"{len(overfull)} overfull lines, the widest {max(overfull):.0f} pt too wide"


@pytest.mark.parametrize("key", sorted(systems()))
def test_no_printed_line_is_longer_than_200_characters(key):
    """Text, Markdown and LaTeX source of every derivation: the humanoid with a box included."""
    cf = canonical(key)
    for fmt, text in (("text", cf.text()), ("markdown", cf.markdown()), ("latex", latex_document(cf))):
        longest = max(text.splitlines(), key=len)
        assert len(longest) <= 200, (fmt, len(longest), longest[:120])


@pytest.mark.parametrize("key", sorted(systems()))
def test_no_double_negation_is_printed(key):
    """(I - X) as a paper writes it, never -(-I + X); no -(-...) or "- -" anywhere."""
    text = canonical(key).text()
    assert not re.search(r"-\(-|- -", text), re.search(r".{0,60}(-\(-|- -).{0,30}", text).group(0)


@needs_tex
@pytest.mark.parametrize("key", ["grasp-soft_synergy_elastic-preload-spatial", "humanoid-box-elastic-geometric-com"])
def test_the_align_fragment_compiles_when_input_into_a_paper(key, tmp_path):
    """``cf.latex()`` is a fragment: a paper that loads amsmath ``\\input``s it."""
    cf = canonical(key)
    (tmp_path / "maps.tex").write_text(cf.latex())
    paper = ("\\documentclass{article}\n\\usepackage{amsmath}\n\\usepackage[margin=2cm,landscape]{geometry}\n"
             "\\allowdisplaybreaks\n\\begin{document}\n\\input{maps}\n\\end{document}\n")
    rc, errors, overfull = compile_tex(tmp_path, "paper", paper)
    assert rc == 0 and not errors and not overfull, (errors, overfull)
