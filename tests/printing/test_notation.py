r"""A paper's own symbols (``--notation FILE``, ``notation=``): renamed formulas, re-read by an
independent parser with the values under the new names, give the dense solve's numbers; a
rename touches its symbol only (``K_c``, never ``K_cq`` or ``sigma`` in ``sigma_r``); plain text
with the renames undone word by word is the text without them; hostile files and values are
refused by name, and the command line exits 2 with one line, writing nothing."""

import json
import os
import re
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from latex_parse import evaluate
from oracles import assert_blocks_close, canonical, sizes_for, system
from test_closed_forms import explicit, point, read_text

import fundamental as F
from fundamental.cli import main
from fundamental.core.expr import Atom, Poly, Sym
from fundamental.printing import latex, latex_document
from fundamental.printing.notation import MAX_NOTATION_BYTES, Notation, read_notation

# renamed to LaTeX the independent reader (tests/latex_parse.py) tokenizes: a command with a subscript
LATEX_NAMES = {"K_c": r"\kappa_{c}", "K_q": r"\kappa_{q}", "G": r"\Gamma", "J": r"\Psi_{h}", "C_u": r"\Xi_{u}",
               "K": r"\Omega", "sigma": r"\varsigma", "w_e": r"\omega_{e}", "C_g": r"\Lambda_{g}"}
# renamed in plain text, each as long as the name it replaces (a folded line folds where it did)
TEXT_NAMES = {"K_c": "Kcc", "K_q": "Kqq", "G": "Γ", "C_u": "Cuu", "K": "Ω", "sigma": "sigmα", "w_e": "wee",
              "C_g": "Cgg"}


def _notation(keys, tex=True, text=True):
    return {**({"latex": {k: LATEX_NAMES[k] for k in keys}} if tex else {}),
            **({"text": {k: TEXT_NAMES[k] for k in keys if k in TEXT_NAMES}} if text else {})}


def _reread_latex(cf, p, tex: str, names: dict):
    """The maps of an align* (definitions in order, then maps), with the symbols' values under
    their renamed LaTeX."""
    sys = cf.system
    values = {names.get(k, sys.parameters[k].sym().tex()): v for k, v in p.items()}
    var = {names.get(v.name, v.tex()): v.name for v in sys.variables}
    body = "\n".join(tex.splitlines()[1:-1])
    entries = re.split(r" \\\\\n(?!\s*&\\quad)", body)
    lines = [re.sub(r"\s+", " ", re.sub(r" \\\\\n\s*&\\quad", " ", e)).strip() for e in entries]
    lines = [re.sub(r" && \\text\{[^}]*\}", "", ln) for ln in lines]
    maps = {}
    for ln in lines:
        if m := re.match(r"^(?P<name>.+?) &:= \\left\((?P<body>.*)\\right\)\^\{-1\}$", ln):
            values[m["name"]] = np.linalg.inv(evaluate(m["body"], values))
        elif m := re.match(r"^(?P<name>.+?) &:= (?P<body>.*)$", ln):
            values[m["name"]] = evaluate(m["body"], values)
        elif m := re.match(r"^(?:(?P<sym>.+?) = )?\\frac\{\\partial (?P<o>.+?)\}\{\\partial (?P<i>.+?)\} &= (?P<body>.*)$",
                           ln):
            maps[var[m["o"]], var[m["i"]]] = None if m["body"] == "0" else evaluate(m["body"], values)
        else:
            raise AssertionError(f"unreadable line {ln!r}")
    return maps


@pytest.mark.parametrize("stack, preload, keys", [
    ("elastic", False, ["K_c", "K_q", "G", "J", "C_u", "K", "w_e", "C_g"]),  # K beside K_c and K_q
    ("soft_synergy_elastic", True, ["K_c", "K_q", "G", "sigma", "w_e", "C_g"]),  # sigma beside sigma_r, K_sigma
])
def test_renamed_latex_re_read_gives_the_dense_solve(stack, preload, keys):
    sys = system(stack, preload)
    cf = canonical(stack, preload)
    p = F.random_params(sys, sizes_for(sys, 9, 8, 2, 6), np.random.default_rng(11))
    ref = F.numeric_canonical_form(sys, p)
    tex = cf.latex(notation=_notation(keys))
    names = {k: LATEX_NAMES[k] for k in keys}
    printed = _reread_latex(cf, p, tex, names)
    assert set(printed) == set(ref.pairs())
    assert_blocks_close([(k, np.zeros_like(ref.map(*k)) if v is None else v, ref.map(*k)) for k, v in printed.items()],
                        1e-9)
    if "C_g" in keys:  # the named block's symbol, on the left of its map
        assert re.search(r"^\\Lambda_\{g\} = \\frac\{\\partial u\}", tex, re.M)


def _undo(text: str, names: dict) -> str:
    """The renames taken back word by word (a name is a whole word: letters, digits, _ and ')."""
    for old, new in names.items():
        text = re.sub(rf"(?<![\w']){re.escape(new)}(?![\w'])", old, text)
    return text


@pytest.mark.parametrize("stack, preload", [("elastic", False), ("soft_synergy_elastic", True)])
def test_renamed_text_undone_is_the_text(stack, preload):
    cf = canonical(stack, preload)
    keys = [k for k in TEXT_NAMES if k in F.printing.documents.symbols(cf)]
    names = {k: TEXT_NAMES[k] for k in keys}
    renamed = cf.text(notation={"text": names})
    assert renamed != cf.text()
    assert _undo(renamed, names) == cf.text()


def test_each_table_renames_its_own_outputs_only():
    cf = canonical("elastic", False)
    only_text, only_tex = _notation(["K_c", "C_g"], tex=False), _notation(["K_c", "C_g"], text=False)
    assert cf.latex(notation=only_text) == cf.latex() and cf.markdown(notation=only_text) == cf.markdown()
    assert cf.text(notation=only_tex) == cf.text()
    assert r"\kappa_{c}^{-1}" in cf.markdown(notation=only_tex) and "K_{c}" not in cf.markdown(notation=only_tex)


def test_a_rename_touches_its_symbol_only():
    """K_c and K_cq side by side: only K_c is renamed, in LaTeX and in text."""
    a, b = Sym("K_c", 3, 3), Sym("K_cq", 3, 3, latex="K_{cq}")
    p = Poly.atom(Atom(a)) @ Poly.atom(Atom(b)) + Poly.atom(Atom(b))
    rng = np.random.default_rng(2)
    A, B = rng.standard_normal((3, 3)), rng.standard_normal((3, 3))
    tex = latex(p, notation={"latex": {"K_c": r"\kappa"}})
    assert np.allclose(evaluate(tex, {r"\kappa": A, "K_{cq}": B}), A @ B + B)
    with pytest.raises(F.ParameterError, match=r"names K_x.*its symbols: K_c, K_cq"):
        latex(p, notation={"latex": {"K_x": r"\kappa"}})


def test_the_closed_forms_renamed_in_text_read_back_to_the_canonical_form():
    cf, params, symbols, form = explicit("precision")
    names = {"theta": "th", "k_c": "kc", "L": "ell", "C_g": "Cg", "K_c": "Kc"}
    text = form.text(notation={"text": names})
    assert "sin(th)" in text and "grasp_compliance Cg =" in text and "Kc = kc * I_4" in text
    renamed = {names.get(n, n): sp.Symbol(names.get(n, n)) for n in symbols}
    back = {renamed[names.get(n, n)]: s for n, s in symbols.items()}
    printed = {k: m.subs(back) for k, m in read_text(text, renamed).items()}
    at = point(symbols, np.random.default_rng(4))
    numbers = {k: np.array(v.subs(at).evalf(), dtype=float) for k, v in params.items()}
    ref = F.numeric_canonical_form(cf.system, numbers)
    for name in form.computed:
        assert np.allclose(np.array(printed[name].subs(at).evalf(), dtype=float), ref.named(name), rtol=1e-10), name


def test_toml_and_json_files_give_the_same_documents(tmp_path):
    cf = canonical("elastic", False)
    (tmp_path / "n.toml").write_text("[latex]\nK_c = '\\kappa_{c}'\nC_g = '\\mathcal{C}'\n[text]\nK_c = \"Kc\"\n")
    (tmp_path / "n.json").write_text(json.dumps({"latex": {"K_c": "\\kappa_{c}", "C_g": "\\mathcal{C}"},
                                                 "text": {"K_c": "Kc"}}))
    for fmt in ("text", "latex", "markdown"):
        a, b = (F.printing.document(cf, fmt, notation=str(tmp_path / f)) for f in ("n.toml", "n.json"))
        assert a == b and a != F.printing.document(cf, fmt)


def test_the_cli_applies_the_notation_to_all_three_outputs(tmp_path, capsys):
    (tmp_path / "n.toml").write_text("[latex]\nK_c = '\\kappa_{c}'\n[text]\nK_c = \"Kcc\"\n")
    argv = ["derive", "grasp", "--levels", "elastic", "--no-preload", "--notation", str(tmp_path / "n.toml")]
    assert main([*argv, "--latex", str(tmp_path / "d.tex"), "--markdown", str(tmp_path / "d.md")]) == 0
    out = capsys.readouterr().out
    cf = canonical("elastic", False)
    assert _undo(out.split("\nwrote ")[0], {"K_c": "Kcc"}).strip() == cf.text().strip()
    assert (tmp_path / "d.md").read_text() == cf.markdown(notation={"latex": {"K_c": r"\kappa_{c}"}})
    doc = (tmp_path / "d.tex").read_text()
    assert r"\kappa_{c}^{-1}" in doc and "K_{c}" not in doc


def test_the_example_report_renames_in_every_variant(capsys):
    names = {"K_c": "Kcc", "S": "Ŝ"}  # S: only the variant with synergies prints it
    assert main(["example", "precision-grasp"]) == 0
    plain = capsys.readouterr().out
    notation = {"text": names}
    from fundamental.studies.grasp_report import run_example
    renamed = run_example("precision-grasp", notation=notation)
    assert "Ŝ" in renamed and renamed != plain
    assert _undo(renamed, names) == plain.removesuffix("\n")


# hostile notations: the call, and the start of the message naming what is wrong
BAD_VALUES = [
    ({"latex": {"K_c": r"\input{/etc/passwd}"}}, r"\[latex\] K_c: \\input could read or write files"),
    ({"latex": {"K_c": r"\include{x}"}}, r"\[latex\] K_c: \\include could read or write"),
    ({"latex": {"K_c": r"\immediate\write18{rm -rf x}"}}, r"\[latex\] K_c: \\immediate could"),
    ({"latex": {"K_c": r"\write18{ls}"}}, r"\[latex\] K_c: \\write could"),
    ({"latex": {"K_c": r"\openin5=/etc/passwd"}}, r"\[latex\] K_c: \\openin could"),
    ({"latex": {"K_c": r"\catcode`\|=0"}}, r"\[latex\] K_c: the character '`'"),
    ({"latex": {"K_c": r"\catcode 124=0"}}, r"\[latex\] K_c: \\catcode could"),
    ({"latex": {"K_c": r"\def\x{y}"}}, r"\[latex\] K_c: \\def could"),
    ({"latex": {"K_c": r"\csname input\endcsname"}}, r"\[latex\] K_c: \\csname could"),
    ({"latex": {"K_c": r"^^5cinput{x}"}}, r"\[latex\] K_c: '\^\^' spells a character"),
    ({"latex": {"K_c": r"\Kc"}}, r"\[latex\] K_c: \\Kc is not a command a symbol's LaTeX may use"),
    ({"latex": {"K_c": "K % the rest"}}, r"\[latex\] K_c: the character '%'"),
    ({"latex": {"K_c": "K$x$"}}, r"\[latex\] K_c: the character '\$'"),
    ({"latex": {"K_c": "K & x"}}, r"\[latex\] K_c: the character '&'"),
    ({"latex": {"K_c": "κ"}}, r"\[latex\] K_c: the character 'κ'"),
    ({"latex": {"K_c": "<script>"}}, r"\[latex\] K_c: the character '<'"),
    ({"latex": {"K_c": "{K"}}, r"\[latex\] K_c: unbalanced braces"),
    ({"latex": {"K_c": "K}{"}}, r"\[latex\] K_c: unbalanced braces"),
    ({"latex": {"K_c": "K_a_b"}}, r"\[latex\] K_c: a double subscript"),
    ({"latex": {"K_c": "K^{*}'"}}, r"\[latex\] K_c: a double superscript"),
    ({"latex": {"K_c": "K_"}}, r"\[latex\] K_c: '_' without its argument"),
    ({"latex": {"K_c": r"\mathbf"}}, r"\[latex\] K_c: \\mathbf without its argument"),
    ({"latex": {"K_c": ""}}, r"\[latex\] K_c: empty"),
    ({"latex": {"K_c": r"\, \;"}}, r"\[latex\] K_c: '\\\\, \\\\;' shows no letter, digit or symbol"),
    ({"latex": {"K_c": r"\mathbf{}"}}, r"\[latex\] K_c: .* shows no letter"),
    ({"latex": {"K_c": "   "}}, r"\[latex\] K_c: empty"),
    ({"latex": {"K_c": "x" * 201}}, r"\[latex\] K_c: expected at most 200 characters"),
    ({"latex": {"K_c": 3}}, r"\[latex\] K_c: expected a string, got int 3"),
    ({"latex": {"K_c": ["a"]}}, r"\[latex\] K_c: expected a string, got list"),
    ({"latex": {"K_c": None}}, r"\[latex\] K_c: expected a string, got NoneType"),
    ({"text": {"K_c": "K c"}}, r"\[text\] K_c: expected a symbol's name in plain text"),
    ({"text": {"K_c": "K*c"}}, r"\[text\] K_c: expected a symbol's name"),
    ({"text": {"K_c": "1K"}}, r"\[text\] K_c: expected a symbol's name"),
    ({"text": {"K_c": 1.5}}, r"\[text\] K_c: expected a string, got float"),
    ({"latex": {"K c": "A"}}, r"\[latex\] 'K c': not a symbol's name"),
    ({"latex": {"K_c": "A", "K_q": "A"}}, r"\[latex\] K_c and K_q are both given 'A'"),
    ({"latex": {"K_c": r"\mathbf{K}_c", "K_q": r"\mathbf{K}_{c}"}}, r"\[latex\] K_c and K_q are both given"),
    ({"text": {"K_c": "A", "G": "A"}}, r"\[text\] G and K_c are both given 'A'"),
    ({"K_c": "A"}, r"K_c: not a table of a notation; put symbols under \[latex\]"),
    ({"latex": "K_c"}, r"\[latex\]: expected a table"),
    ({}, r"renames nothing"),
    ({"latex": {}, "text": {}}, r"renames nothing"),
    (3, r"expected a TOML or JSON file, a mapping"),
    ([("K_c", "A")], r"expected a TOML or JSON file, a mapping"),
    (Notation({"K_c": r"\input{x}"}), r"\[latex\] K_c: \\input could"),  # built by hand: checked all the same
    (Notation({}, {"K_c": "K c"}), r"\[text\] K_c: expected a symbol's name"),
    (1 + 2j, r"expected a real value"),
    (float("nan"), r"expected a finite number"),
]


@pytest.mark.parametrize("notation, message", BAD_VALUES, ids=[str(i) for i in range(len(BAD_VALUES))])
def test_hostile_values_are_refused_naming_the_key(notation, message):
    cf = canonical("elastic", False)
    with pytest.raises(F.ParameterError, match=r"^notation(: | \S+: )" + message):
        cf.latex(notation=notation)


@pytest.mark.parametrize("notation, message", [
    ({"latex": {"K_x": "A", "C_gg": "B"}}, r"\[latex\] names C_gg, K_x, not symbols of what is printed"),
    ({"text": {"theta": "th"}}, r"\[text\] names theta, not symbols"),
    ({"latex": {"K_c": "K_{q}"}}, r"\[latex\] K_c is given 'K_\{q\}', which is how K_q prints"),
    ({"latex": {"K_c": "K_q"}}, r"\[latex\] K_c is given 'K_q', which is how K_q prints"),
    ({"text": {"K_c": "C_u"}}, r"\[text\] K_c is given 'C_u', which is how C_u prints"),
])
def test_names_are_checked_against_what_the_form_prints(notation, message):
    cf = canonical("elastic", False)
    with pytest.raises(F.ParameterError, match="^notation: " + message) as e:
        cf.text(notation=notation)
    if "names" in message:  # the known ones listed: every parameter, variable and named block's symbol
        known = re.search(r"its symbols: ([^(]*)", str(e.value)).group(1).split(", ")
        sys = cf.system
        assert set(sys.parameters) | {v.name for v in sys.variables} | {"C_g", "T_f", "R_f", "R_u"} <= \
            {k.strip() for k in known}


def test_a_swap_of_two_names_is_not_a_collision():
    cf = canonical("elastic", False)
    swapped = cf.text(notation={"text": {"K_c": "K_q", "K_q": "K_c"}})
    assert swapped != cf.text()
    assert swapped.replace("K_q", "\0").replace("K_c", "K_q").replace("\0", "K_c") == cf.text()


def _files(tmp_path):
    """Hostile notation files: name -> (path, the start of the message)."""
    out = {}
    (tmp_path / "dir.toml").mkdir()
    out["a folder"] = (tmp_path / "dir.toml", "is a folder, not a file")
    os.mkfifo(tmp_path / "fifo.toml")
    out["a FIFO"] = (tmp_path / "fifo.toml", "is a FIFO, not a file")
    os.symlink(os.devnull, tmp_path / "dev.toml")
    out["a link to a device"] = (tmp_path / "dev.toml", "is a character device, not a file")
    os.symlink("/dev/zero", tmp_path / "zero.toml")
    out["a link to /dev/zero"] = (tmp_path / "zero.toml", "is a character device, not a file")
    (tmp_path / "huge.toml").write_text("# " + "x" * MAX_NOTATION_BYTES)
    out["huge"] = (tmp_path / "huge.toml", f"{MAX_NOTATION_BYTES + 2} bytes, more than the 65536 this reads")
    (tmp_path / "latin1.toml").write_bytes("[latex]\nK_c = 'é'\n".encode("latin-1"))
    out["not UTF-8"] = (tmp_path / "latin1.toml", r"not UTF-8 text \(byte 15\)")
    (tmp_path / "bad.toml").write_text("[latex\nK_c = 'A'\n")
    out["invalid TOML"] = (tmp_path / "bad.toml", "not valid TOML")
    (tmp_path / "twice.toml").write_text("[latex]\nK_c = 'A'\nK_c = 'B'\n")
    out["a key twice in TOML"] = (tmp_path / "twice.toml", "not valid TOML")
    (tmp_path / "bad.json").write_text('{"latex": {"K_c": "A",}}')
    out["invalid JSON"] = (tmp_path / "bad.json", "not valid JSON")
    (tmp_path / "twice.json").write_text('{"latex": {"K_c": "A", "K_c": "B"}}')
    out["a key twice in JSON"] = (tmp_path / "twice.json", "not valid JSON: the key 'K_c' is given twice")
    (tmp_path / "deep.json").write_text("[" * 60000)
    out["nested past the recursion limit"] = (tmp_path / "deep.json", "not valid JSON")
    (tmp_path / "deep.toml").write_text("a = " + "[" * 30000)
    out["TOML nested past the recursion limit"] = (tmp_path / "deep.toml", "not valid TOML")
    (tmp_path / "list.json").write_text('["K_c"]')
    out["a JSON list"] = (tmp_path / "list.json", "expected tables")
    (tmp_path / "input.toml").write_text("[latex]\nK_c = '\\input{/etc/passwd}'\n")
    out["\\input"] = (tmp_path / "input.toml", r"\[latex\] K_c: \\input could read or write files")
    (tmp_path / "n.txt").write_text("[latex]\nK_c = 'A'\n")
    out["another suffix"] = (tmp_path / "n.txt", "expected a .toml or .json file")
    out["missing"] = (tmp_path / "missing.toml", "no such file or directory")
    return out


def test_hostile_files_are_refused_by_the_api(tmp_path):
    for what, (path, message) in _files(tmp_path).items():
        with pytest.raises(F.ParameterError, match=f"^notation {re.escape(str(path))}: {message}"):
            read_notation(str(path))
        with pytest.raises(F.ParameterError, match="^notation"):  # through a printer, a path as a Path too
            canonical("rigid", False).text(notation=path)
        assert what


def test_hostile_files_exit_2_with_one_line_writing_nothing(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for what, (path, message) in _files(tmp_path).items():
        before = sorted(os.listdir(tmp_path))
        code = main(["derive", "grasp", "--levels", "rigid", "--no-preload", "--notation", str(path),
                     "--latex", "out.tex", "--markdown", "out.md"])
        err = capsys.readouterr().err
        assert code == 2, (what, err)
        assert re.fullmatch(f"error: --notation {re.escape(str(path))}: {message}.*\n", err), (what, err)
        assert sorted(os.listdir(tmp_path)) == before, what


@pytest.mark.parametrize("argv", [
    ["derive", "grasp", "--levels", "rigid", "--no-preload", "--latex", "out.tex"],
    ["example", "precision-grasp", "--symbolic", "--out", "closed"],
])
def test_an_unknown_name_exits_2_before_any_file_is_written(argv, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "n.toml").write_text("[latex]\nK_cq = 'A'\n")
    assert main([*argv, "--notation", "n.toml"]) == 2
    err = capsys.readouterr().err.strip().splitlines()  # after --symbolic's progress lines
    assert [e for e in err if e.startswith("error:")] == err[-1:] and "Traceback" not in "".join(err), err
    assert err[-1].startswith("error: --notation n.toml: [latex] names K_cq, not symbols"), err
    assert sorted(os.listdir(tmp_path)) == ["n.toml"]


def test_the_latex_document_takes_the_notation():
    cf = canonical("elastic", False)
    doc = latex_document(cf, "x", notation={"latex": {"w_e": r"\omega_{e}"}})
    assert "inputs $\\omega_{e}, q_{r}$" in doc and "w_{e}" not in doc


@pytest.mark.parametrize("page", ["README.md", "docs/getting-started.md"])
def test_the_documented_notation_files_work(page, tmp_path):
    """The TOML examples of the README and the getting-started guide rename what they say."""
    text = (Path(__file__).resolve().parents[2] / page).read_text()
    blocks = re.findall(r"```toml\n(.*?)```", text, re.S)
    assert blocks
    cf = canonical("soft_synergy_elastic", False)
    for i, block in enumerate(blocks):
        (tmp_path / f"{i}.toml").write_text(block)
        tex = cf.latex(notation=str(tmp_path / f"{i}.toml"))
        assert r"\mathcal{C} = \frac{\partial u}" in tex and r"\mathbf{K}_{\mathrm{c}}" in tex and "K_{c}" not in tex
