"""The printed formulas: re-read by an independent parser, they give the derived numbers;
no map prints a nested inverse; without preload they read as docs/theory/canonical-forms.md."""

import re

import numpy as np
import pytest
from latex_parse import evaluate
from oracles import STACKS, assert_blocks_close, canonical, sizes_for, system

import fundamental as F
from fundamental.printing import latex_document

DEF_TEX = re.compile(r"^(?P<name>.+?) &:= \\left\((?P<body>.*)\\right\)\^\{-1\}$")
MAP_TEX = re.compile(r"^(?:.+? = )?\\frac\{\\partial (?P<o>.+?)\}\{\\partial (?P<i>.+?)\} &= (?P<body>.*?)"
                     r"(?: && \\text\{.*\})?$")
DEF_TXT = re.compile(r"^(?P<name>\S+) := \((?P<body>.*)\)\^-1$")
SUB_TEX = re.compile(r"^(?P<name>.+?) &:= (?P<body>.*)$")  # a named repeated sum, X_k := ...
SUB_TXT = re.compile(r"^(?P<name>\S+) := (?P<body>.*)$")
MAP_TXT = re.compile(r"^M\[(?P<o>\w+), (?P<i>\w+)\] = (?P<body>.*?)(?:   # .*)?$")


def _instance(stack, preload, seed=3):
    sys = system(stack, preload)
    p = F.random_params(sys, sizes_for(sys, 9, 8, 2, 6), np.random.default_rng(seed))
    return sys, p


def _reread(cf, p, fmt):
    """Evaluate the printed definitions in order, then every printed map."""
    sys = cf.system
    if fmt == "latex":
        values = {sys.parameters[k].sym().tex(): v for k, v in p.items()}
        body = "\n".join(cf.latex().splitlines()[1:-1])
        # entries end at a line break not followed by a continuation (a broken formula's "&\quad")
        entries = re.split(r" \\\\\n(?!\s*&\\quad)", body)
        lines = [re.sub(r"\s+", " ", re.sub(r" \\\\\n\s*&\\quad", " ", e)).strip() for e in entries]
        # a broken formula carries its tag on its first line: take it out wherever it stands
        lines = [re.sub(r" && \\text\{[^}]*\}", "", ln) for ln in lines]
        d_re, s_re, m_re = DEF_TEX, SUB_TEX, MAP_TEX
        var = {v.tex(): v.name for v in sys.variables}
    else:
        values = dict(p)
        text = re.sub(r"\n {4,}", " ", cf.text())  # a folded line continues on deeper-indented ones
        lines = [ln.strip() for ln in text.splitlines() if ":=" in ln or ln.strip().startswith("M[")]
        d_re, s_re, m_re = DEF_TXT, SUB_TXT, MAP_TXT
        var = {v.name: v.name for v in sys.variables}
    maps = {}
    for ln in lines:
        if m := d_re.match(ln):
            values[m["name"]] = np.linalg.inv(evaluate(m["body"], values, fmt))
        elif m := s_re.match(ln):
            values[m["name"]] = evaluate(m["body"], values, fmt)
        elif m := m_re.match(ln):
            body = m["body"]
            maps[var[m["o"]], var[m["i"]]] = None if body == "0" else evaluate(body, values, fmt)
        else:
            raise AssertionError(f"unreadable line {ln!r}")
    return maps


@pytest.mark.parametrize("fmt", ["latex", "text"])
@pytest.mark.parametrize("preload", [False, True])
@pytest.mark.parametrize("stack", STACKS)
def test_printed_formulas_evaluate_to_the_derived_numbers(stack, preload, fmt):
    sys, p = _instance(stack, preload)
    cf = canonical(stack, preload)
    ref = F.numeric_canonical_form(sys, p)
    printed = _reread(cf, p, fmt)
    assert set(printed) == set(ref.pairs())
    triples = [(k, np.zeros_like(ref.map(*k)) if v is None else v, ref.map(*k)) for k, v in printed.items()]
    assert_blocks_close(triples, 1e-9)


@pytest.mark.parametrize("preload", [False, True])
@pytest.mark.parametrize("stack", STACKS)
def test_no_map_prints_a_nested_inverse(stack, preload):
    cf = canonical(stack, preload)
    text = cf.latex()
    maps = [ln for ln in text.splitlines() if "&=" in ln]
    for ln in maps:
        assert "\\right)^{-1}" not in ln, ln  # only symbols are inverted inside maps
    defs = [ln for ln in text.splitlines() if "&:=" in ln and ln.endswith("\\right)^{-1} \\\\")
            or ln.endswith("\\right)^{-1}")]
    names = [ln.split("&:=")[0].strip() for ln in defs]
    assert len(names) == len(set(names)) == len(cf.definitions)


def expanded(text: str) -> str:
    """The printed text with every named repeated sum (X_k := ...) written back in parentheses."""
    subs = re.findall(r"^\s*(X_\d+) := (.*)$", text, re.M)
    for name, body in reversed(subs):  # later names may use earlier ones
        text = re.sub(rf"\b{name}\b(?! :=)", f"({body})", text)
    return text


def test_without_preload_the_forms_read_as_math_md():
    """docs/theory/canonical-forms.md: C_g = (G K G^T)^{-1}, T_f = -K G^T C_g, R_f = (I - K G^T C_g G) K J S,
    R_u = C_g G K J S, with K = (K_c^{-1} + J K_q^{-1} J^T + J S K_sigma^{-1} S^T J^T)^{-1}
    (here C_g is printed as the named intermediate C_u)."""
    cf = canonical("soft_synergy_elastic", False)
    text = expanded(cf.text())
    assert "C_u := (G K G^T)^-1" in text
    assert "M[u, w_e] = C_u" in text
    assert "M[f, w_e] = -K G^T C_u" in text
    assert "M[f, sigma_r] = (I - K G^T C_u G) K J S" in text
    assert "M[u, sigma_r] = C_u G K J S" in text
    # K itself: same numbers as docs/theory's K
    sys, p = _instance("soft_synergy_elastic", False)
    K_line = next(ln.strip() for ln in text.splitlines() if ln.strip().startswith("K :="))
    K = np.linalg.inv(evaluate(DEF_TXT.match(K_line)["body"], dict(p), "text"))
    inv = np.linalg.inv
    J, S = p["J"], p["S"]
    K_math = inv(inv(p["K_c"]) + J @ inv(p["K_q"]) @ J.T + J @ S @ inv(p["K_sigma"]) @ S.T @ J.T)
    assert np.linalg.norm(K - K_math) < 1e-10 * np.linalg.norm(K_math)


def test_with_preload_the_forms_follow_math_md_grouping():
    """docs/theory/canonical-forms.md with preload: K_S, P, D, C_g = (G D)^{-1}, T_f = -D C_g."""
    text = expanded(canonical("soft_synergy_elastic", True).text())
    assert "C_sigma := (Sigma + K_sigma + S^T K_q S)^-1" in text  # K_S^{-1}
    assert "C_q := (Q + K_q + J^T K_c J - K_q S C_sigma S^T K_q)^-1" in text  # P^{-1}
    assert "C_u := (G K_c (J C_q (U - J^T K_c G^T) + G^T))^-1" in text  # (G D)^{-1}, H = U - J^T K_c G^T
    assert "M[f, w_e] = -K_c (J C_q (U - J^T K_c G^T) + G^T) C_u" in text  # -D C_g


def _flat(entry: str) -> str:
    """One printed entry on one line: line breaks, continuation marks and alignment removed."""
    entry = re.sub(r"\\begin\{aligned\}|\\end\{aligned\}", "", entry)
    entry = re.sub(r" ?\\\\\n\s*&\\quad", " ", entry).replace("&&", "\\qquad").replace("&", "")
    return re.sub(r"\s+", " ", entry).strip()


def test_markdown_and_latex_document_carry_the_same_formulas(tmp_path):
    cf = canonical("soft_synergy_elastic", True)
    md = cf.markdown()
    doc = latex_document(cf)
    body = "\n".join(cf.latex().splitlines()[1:-1])
    assert doc.startswith("% Generated by fundamental") and "\\documentclass{article}" in doc
    raw = re.split(r" \\\\\n(?!\s*&\\quad)", body)
    assert all(e in doc for e in raw)
    entries = [_flat(e) for e in raw]
    math = [_flat(m) for m in re.findall(r"^\$\$\s*(.*?)\s*\$\$$", md, flags=re.M | re.S)]
    assert len(math) == len(entries) and math == entries
    sys, p = _instance("soft_synergy_elastic", True)
    values = {sys.parameters[k].sym().tex(): v for k, v in p.items()}
    ref = cf.evaluate(p)
    for m in math:
        if ":=" in m:
            name, body = m.split(" := ")
            if re.search(r"\\(right|bigr)\)\^\{-1\}$", body):
                inner = re.sub(r"^\\(left|bigl)\(|\\(right|bigr)\)\^\{-1\}$", "", body)
                values[name] = np.linalg.inv(evaluate(inner, values))
            else:  # a named repeated sum
                values[name] = evaluate(body, values)
    rf = next(m for m in math if m.startswith("R_{f}"))
    value = evaluate(rf.split(" = ", 2)[2].split(" \\qquad")[0], values)
    assert np.linalg.norm(value - ref.named("controllable_internal_forces")) < 1e-9 * np.linalg.norm(value)


def test_notebook_rendering_is_latex():
    cf = canonical("elastic", False)
    s = cf._repr_latex_()
    assert s.startswith("$\\displaystyle \\begin{aligned}") and s.endswith("\\end{aligned}$")
    assert system("elastic", False)._repr_latex_().startswith("$\\displaystyle \\Phi = ")


@pytest.mark.parametrize("fmt", ["latex", "text"])
@pytest.mark.parametrize("key", ["humanoid-box-elastic-geometric-com", "humanoid-elastic-geometric-com"])
def test_whole_body_formulas_with_named_sums_evaluate_to_the_dense_solve(key, fmt):
    """The whole-body forms print with their repeated sums named (X_1 := ...): re-read, every
    map equals the dense solve of the whole coefficient matrix."""
    from golden import canonical

    from fundamental.analysis.verification import default_sizes

    cf = canonical(key)
    assert "X_1 := " in cf.text()
    p = F.random_params(cf.system, default_sizes(cf.system), np.random.default_rng(5))
    ref = F.numeric_canonical_form(cf.system, p)
    printed = _reread(cf, p, fmt)
    assert set(printed) == set(ref.pairs())
    triples = [(k, np.zeros_like(ref.map(*k)) if v is None else v, ref.map(*k)) for k, v in printed.items()]
    assert_blocks_close(triples, 1e-8)
