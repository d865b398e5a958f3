r"""Entry-level closed forms for papers (printing.closed_forms, CanonicalForm.explicit): the
printed text, read back, equals the numeric canonical form; the LaTeX compiles, complete and as
an \input fragment; the shared factors are named once."""

import re

import numpy as np
import pytest
import sympy as sp
from test_latex_compiles import compile_tex, needs_tex

import fundamental as F
from fundamental.cli import main
from fundamental.studies import examples

CASES = {"precision": {}, "precision-synergies": {"synergies": [[1, 0], [1, 0], [0, 1], [0, 1]]}}
_FORMS = {}


def explicit(case):
    if case not in _FORMS:
        system, params, symbols = examples.precision_grasp_symbolic(**CASES[case])
        cf = F.canonical_form(system)
        _FORMS[case] = (cf, params, symbols, cf.explicit(params))
    return _FORMS[case]


def point(symbols, rng):
    return {s: (rng.uniform(0.2, 1.2) if name == "theta" else rng.uniform(0.5, 3.0)) for name, s in symbols.items()}


def read_text(text, symbols):
    """The blocks of the plain-text closed forms, parsed back: name -> SymPy matrix."""
    names = {str(s): s for s in symbols.values()}
    lines = text.splitlines()
    deltas, blocks, current = {}, {}, None
    for i, line in enumerate(lines):
        while i + 1 < len(lines) and lines[i + 1].startswith("        "):  # a folded continuation
            line, i = line + lines[i + 1].strip(), i + 1
        m = re.match(r"  (Delta_\d+) = (.*)", line)
        if m:
            deltas[sp.Symbol(m.group(1))] = sp.sympify(m.group(2), locals=names)
            continue
        m = re.match(r"  (\w+)(?: \w+)? = ?(.*?)(?: \*)?(?: (I_\d+))?$", line)
        if m and not line.startswith("    "):
            front = sp.sympify(m.group(2) or "1", locals=names)
            current = [front, [], m.group(3)]
            blocks[m.group(1)] = current
        elif line.startswith("    [") and current is not None:
            current[1].append([sp.sympify(x, locals=names) for x in line.strip()[1:-1].split(", ")])
    out = {}
    for name, (front, rows, identity) in blocks.items():
        body = sp.eye(int(identity[2:])) if identity else sp.Matrix(rows)
        out[name] = (front * body).subs(deltas)
    return out


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_printed_closed_forms_equal_the_numeric_canonical_form(case):
    cf, params, symbols, form = explicit(case)
    printed = read_text(form.text(), symbols)
    assert set(printed) >= set(form.computed) | set(params)
    rng = np.random.default_rng(7)
    for _ in range(4):
        at = point(symbols, rng)
        numbers = {k: np.array(v.subs(at).evalf(), dtype=float) for k, v in params.items()}
        num = cf.evaluate(numbers)
        ref = F.numeric_canonical_form(cf.system, numbers)
        for name in form.computed:
            got = np.array(printed[name].subs(at).evalf(), dtype=float)
            assert np.allclose(got, ref.named(name), rtol=1e-10, atol=1e-12), name
            assert np.allclose(got, num.named(name), rtol=1e-10, atol=1e-12), name
        for k in params:  # the parameters print as they went in
            assert np.allclose(np.array(printed[k].subs(at).evalf(), dtype=float), numbers[k]), k


@pytest.mark.parametrize("case", sorted(CASES))
def test_each_named_factor_is_shared_or_long_and_defined_once(case):
    *_, form = explicit(case)
    text = form.text()
    defined = re.findall(r"^  (Delta_\d+) = ", text, re.M)
    assert defined == [f"Delta_{i + 1}" for i in range(len(defined))] and defined
    body = text.split("named blocks:")[1]
    for d in defined:
        expr = re.search(rf"^  {d} = (.*)$", text, re.M).group(1)
        uses = len(re.findall(rf"\b{d}\b", body))
        assert uses >= 2 or len(expr) > 40, (d, uses, expr)


@pytest.mark.parametrize("case", sorted(CASES))
def test_no_line_is_longer_than_200_characters(case):
    *_, form = explicit(case)
    for text in (form.text(), form.latex(), form.latex_document(), form.markdown()):
        assert max(len(x) for x in text.splitlines()) <= 200


@needs_tex
@pytest.mark.parametrize("case", sorted(CASES))
def test_the_document_and_the_fragment_compile(case, tmp_path):
    *_, form = explicit(case)
    rc, errors, overfull = compile_tex(tmp_path, "closed", form.latex_document("fundamental example x --symbolic"))
    assert rc == 0 and not errors and not overfull, (errors, overfull)
    (tmp_path / "fragment.tex").write_text(form.latex())
    wrapper = ("\\documentclass{article}\n\\usepackage{amsmath,amssymb}\n\\usepackage[margin=2cm,landscape]{geometry}\n"
               "\\begin{document}\n\\input{fragment}\n\\end{document}\n")
    rc, errors, overfull = compile_tex(tmp_path, "paper", wrapper)
    assert rc == 0 and not errors and not overfull, (errors, overfull)


def test_cli_writes_latex_and_markdown_with_progress_on_stderr(tmp_path, capsys):
    out = tmp_path / "closed"
    assert main(["example", "precision-grasp", "--symbolic", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert sorted(p.name for p in out.iterdir()) == ["closed-forms-fragment.tex", "closed-forms.md", "closed-forms.tex"]
    assert "GEROME-B" in captured.err and "named blocks in closed form" in captured.err
    md = (out / "closed-forms.md").read_text()
    assert "\\Delta_{1}" in md and "C_{g}" in md and "\\sin" in md
    assert "\\documentclass" in (out / "closed-forms.tex").read_text()
    assert "\\documentclass" not in (out / "closed-forms-fragment.tex").read_text()


def test_cli_prints_the_text_without_out(capsys):
    assert main(["example", "precision-grasp", "--symbolic"]) == 0
    out = capsys.readouterr().out
    assert "grasp_compliance C_g =" in out and "Delta_1 =" in out and "K_c = k_c * I_4" in out
    assert "⎢" not in out  # no terminal pretty-print


def _matrix(form, block: str) -> str:
    """The body of a block's bmatrix in the LaTeX fragment."""
    entry = next(e for e in form.latex().split(" \\\\\n") if e.startswith(block + " &= "))
    return re.search(r"\\begin\{bmatrix\}(.*)\\end\{bmatrix\}", entry, re.S).group(1)


def test_every_fraction_in_a_matrix_cell_is_set_in_display_style():
    *_, form = explicit("precision")
    body = _matrix(form, "C_{g}")
    rows = re.split(r"\\\\(?: \\noalign\{\\vskip 1ex\})?", body)
    cells = [c.strip() for row in rows for c in row.split("&")]
    assert len(cells) == 9 and sum("\\frac" in c for c in cells) == 5  # C_g: 3 x 3, zeros off the cross
    assert all(c.startswith("\\displaystyle ") for c in cells if "\\frac" in c)
    assert not any("displaystyle" in c for c in cells if "\\frac" not in c)
    assert "\\displaystyle" in form.markdown() and "\\noalign" not in form.markdown()  # MathJax: \\[1ex]


@needs_tex
def test_tex_sets_the_printed_matrix_taller_than_in_text_style(tmp_path):
    """Measured by TeX: the printed C_g against the same matrix as a bmatrix sets it by default
    (text style, no room between rows); display-size fractions make it at least a third taller."""
    *_, form = explicit("precision")
    printed = _matrix(form, "C_{g}")
    plain = re.sub(r"\\noalign\{\\vskip 1ex\}|\\displaystyle ", "", printed)
    measure = "".join(f"\\sbox\\B{{$\\displaystyle \\begin{{bmatrix}}{m}\\end{{bmatrix}}$}}"
                      f"\\typeout{{SIZE {name} \\the\\dimexpr\\ht\\B+\\dp\\B\\relax}}\n"
                      for name, m in (("printed", printed), ("plain", plain)))
    doc = ("\\documentclass{article}\n\\usepackage{amsmath}\n\\newsavebox\\B\n\\begin{document}\n"
           f"{measure}\\end{{document}}\n")
    rc, errors, _ = compile_tex(tmp_path, "measure", doc)
    assert rc == 0 and not errors, errors
    size = dict(re.findall(r"SIZE (\w+) ([0-9.]+)pt", (tmp_path / "measure.log").read_text()))
    assert float(size["printed"]) > 4 / 3 * float(size["plain"]), size
