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
from fundamental.printing.documents import symbols
from fundamental.printing.notation import read_notation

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


# a paper's notation: alphabets, accents, Greek letters, a prime and a top-level superscript
# (K_q^{-1} then needs braces: K^{\star}^{-1} is TeX's double superscript)
NOTATION = """\
[latex]
K_c = '\\mathbf{K}_{\\mathrm{c}}'
K_q = 'K^{\\star}'
J = "J'"
G = '\\boldsymbol{\\Gamma}'
C_g = '\\mathcal{C}'
C_u = '\\tilde{C}_{u}'
w_e = '\\hat{\\boldsymbol{w}}_{e}'
sigma_r = '\\bar{\\sigma}_{\\mathrm{ref}}'
theta = '\\vartheta'
k_c = '\\kappa_{c}'
Delta_1 = '\\mathfrak{D}'
"""


@needs_tex
@pytest.mark.parametrize("key", ["grasp-elastic-no-preload-spatial", "grasp-soft_synergy_elastic-preload-spatial"])
def test_a_document_printed_with_a_notation_file_compiles(key, tmp_path):
    (tmp_path / "paper.toml").write_text(NOTATION)
    cf = canonical(key)
    nota = read_notation(str(tmp_path / "paper.toml")).only(symbols(cf))  # the closed forms' scalars: not a derivation's
    doc = latex_document(cf, f"fundamental derive {key} --notation paper.toml", nota)
    assert r"\mathbf{K}_{\mathrm{c}}" in doc and "K_{c}" not in doc and r"{K^{\star}}" in doc  # {K^{\star}}^{-1} in elastic
    rc, errors, overfull = compile_tex(tmp_path, "derivation", doc)
    assert rc == 0 and not errors, errors
    assert not overfull, f"{len(overfull)} overfull lines, the widest {max(overfull):.0f} pt too wide"


@needs_tex
def test_the_closed_forms_printed_with_a_notation_file_compile(tmp_path):
    from fundamental.studies.grasp_report import symbolic_example, write_symbolic

    (tmp_path / "paper.toml").write_text(NOTATION)
    form = symbolic_example("precision-grasp")
    nota = read_notation(str(tmp_path / "paper.toml")).only(("K_c", "C_g", "theta", "k_c", "Delta_1", "G", "J"))
    paths = write_symbolic(form, tmp_path / "closed", "fundamental example precision-grasp --symbolic", nota)
    doc = paths[0].read_text()
    assert r"\mathfrak{D}" in doc and r"\vartheta" in doc and "\\theta" not in doc
    rc, errors, overfull = compile_tex(tmp_path / "closed", "closed-forms", doc)
    assert rc == 0 and not errors and not overfull, (errors, overfull)


def _body(tex: str) -> list:
    """The lines of a LaTeX text that TeX reads, each without its comment."""
    return [re.sub(r"(?<!\\)%.*", "", line) for line in tex.splitlines()]


def test_no_repository_path_in_any_latex_the_toolkit_writes(tmp_path, monkeypatch):
    """The LaTeX outputs (derive --latex, the align* fragment, the notebook's, example --symbolic's
    document and fragment) and every LaTeX template: a docs/ or .md path means nothing in a
    paper, except on a comment line."""
    from fundamental.cli import main
    from fundamental.printing import notebook_latex
    from fundamental.templating import template_dir

    monkeypatch.chdir(tmp_path)
    outputs = {}
    assert main(["derive", "grasp", "--levels", "elastic", "--no-preload", "--latex", "derive.tex"]) == 0
    assert main(["derive", "humanoid", "--joints", "rigid", "--no-geometric", "--latex", "humanoid.tex"]) == 0
    assert main(["example", "precision-grasp", "--symbolic", "--out", "closed"]) == 0
    for p in [tmp_path / "derive.tex", tmp_path / "humanoid.tex", *sorted((tmp_path / "closed").glob("*.tex"))]:
        outputs[p.name] = p.read_text()
    cf = canonical("grasp-elastic-no-preload-spatial")
    outputs.update({"fragment": cf.latex(), "notebook": notebook_latex(cf)})
    outputs.update({p.name: p.read_text() for p in template_dir().glob("*.tex.j2")})
    assert len(outputs) == 8
    for name, tex in outputs.items():
        bad = [line for line in _body(tex) if re.search(r"docs/|\.md\b", line)]
        assert not bad, (name, bad)
    assert "docs/theory/canonical-forms.md" in outputs["derive.tex"]  # on its comment line: the test reads comments out
