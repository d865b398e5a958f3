"""Golden files: the printed derivations and the generated C, kept in ``tests/golden/`` so that a
change to elimination, factoring, printing or lowering shows up as a reviewable diff.

    python tests/golden.py            # compare, print the files that differ (exit 1 if any)
    python tests/golden.py --update   # rewrite the golden files from the current code

``tests/test_golden.py`` runs the comparison in the test suite. What is covered: every named
grasp stack with and without preload, spatial and planar; every FLME variant (elastic / rigid
joints, with / without geometric terms, with / without CoM); the humanoid with a box in the
same eight variants; each as plain text (with the pivot trace), LaTeX and Markdown; and the C
evaluators of four generation cases (scalar and matrix shapes, structured inputs, preload).
"""

from __future__ import annotations

import argparse
import difflib
import functools
import itertools
import re
import sys
import tempfile
from pathlib import Path

GOLDEN = Path(__file__).resolve().parent / "golden"
STACKS = ("rigid", "elastic", "hard_synergy", "soft_synergy", "soft_synergy_elastic", "adaptive_synergy")

# name -> (model, keyword arguments of its builder)
def systems() -> dict:
    out = {}
    for stack, preload, planar in itertools.product(STACKS, (True, False), (False, True)):
        key = f"grasp-{stack}-{'preload' if preload else 'no-preload'}-{'planar' if planar else 'spatial'}"
        out[key] = ("grasp", dict(levels=stack, preload=preload, n_w=3 if planar else 6))
    # the equilibrium manifold's terms: a world-fixed load (W), variable stiffness (P_q, P_sigma, p)
    out["grasp-elastic-preload-planar-world-load"] = ("grasp", dict(levels="elastic", n_w=3, world_load=True))
    out["grasp-vsa-preload-planar-world-load"] = ("grasp", dict(levels="vsa", n_w=3, world_load=True))
    out["grasp-soft_synergy_vsa-preload-spatial"] = ("grasp", dict(levels="soft_synergy_vsa"))
    for model in ("humanoid", "humanoid-box"):
        for joints, geometric, com in itertools.product(("elastic", "rigid"), (True, False), (True, False)):
            key = f"{model}-{joints}-{'geometric' if geometric else 'no-geometric'}-{'com' if com else 'no-com'}"
            out[key] = (model, dict(joints=joints, geometric=geometric, com=com))
    return out


# name -> (model, builder arguments, generate() arguments)
CODEGEN = {
    "allegro_cfge": ("grasp", dict(levels="soft_synergy_elastic", preload=False),
                     dict(sizes={"n_c": 12, "n_q": 16, "n_s": 2},
                          structure={"K_c": "diagonal", "K_q": "diagonal", "K_sigma": "diagonal"},
                          outputs="named", shape="sx")),
    "preload_mx": ("grasp", dict(levels="soft_synergy_elastic", preload=True),
                   dict(sizes={"n_c": 9, "n_q": 8, "n_s": 2}, structure=None, outputs="all", shape="mx")),
    "planar_sym": ("grasp", dict(levels="elastic", preload=True, n_w=3),
                   dict(sizes={"n_c": 4, "n_q": 4}, structure={"K_q": "symmetric", "U": "zero"},
                        outputs="f:q_r,u:w_e", shape="sx")),
    "flme": ("humanoid", dict(joints="elastic", geometric=True, com=True),
             dict(sizes={"n_c": 12, "n_q": 10}, structure={"K_c": "diagonal"}, outputs="named", shape="auto")),
}


def build(model: str, kwargs: dict):
    import fundamental as F

    make = {"grasp": F.models.grasp, "humanoid": F.models.humanoid, "humanoid-box": F.models.humanoid_with_box}
    return make[model](**kwargs)


@functools.lru_cache(maxsize=None)
def canonical(key: str):
    """The canonical form of systems()[key], derived once per test session (the humanoid with a
    box takes ~22 s, and the golden, LaTeX and printing tests all read it)."""
    import fundamental as F

    model, kwargs = systems()[key]
    return F.canonical_form(build(model, kwargs))


def derivations(names=None) -> dict:
    """Relative path -> text of every printed derivation."""

    out = {}
    for key in systems():
        if names and key not in names:
            continue
        cf = canonical(key)
        out[f"derive/{key}.txt"] = cf.text() + "\n\n" + cf.trace() + "\n"
        out[f"derive/{key}.tex"] = cf.latex() + "\n"
        out[f"derive/{key}.md"] = cf.markdown()
    return out


def generated(names=None) -> dict:
    """Relative path -> text of every file of the generated evaluators (no build products)."""
    import codegen
    import fundamental as F

    out = {}
    for name, (model, kwargs, gen) in CODEGEN.items():
        if names and name not in names:
            continue
        cf = F.canonical_form(build(model, kwargs))
        with tempfile.TemporaryDirectory() as tmp:
            folder = codegen.generate(cf, name=name, out_dir=Path(tmp) / name, command=f"golden case {name}", **gen)
            for f in sorted(folder.iterdir()):
                out[f"codegen/{name}/{f.name}"] = f.read_text()
    return out


def expected() -> dict:
    return {str(p.relative_to(GOLDEN)): p.read_text() for p in sorted(GOLDEN.rglob("*")) if p.is_file()}


FLOAT = re.compile(r"-?\d+\.\d+(?:e[-+]?\d+)?")


def _comparable(path: str, text: str | None) -> str | None:
    """The text as compared: a test program's reference numbers (computed by numpy, whose last
    digits follow the BLAS it runs on) to 10 significant digits, and the manifest's hash of a
    test program masked; everything else, the evaluators included, byte for byte."""
    if text is None or not path.startswith("codegen/"):
        return text
    if Path(path).name.startswith("test_"):
        return FLOAT.sub(lambda m: f"{float(m.group(0)):.10g}", text)
    if path.endswith(".fundamental-codegen.json"):
        return re.sub(r'("test_[^"]+": )"[0-9a-f]{64}"', r'\1"<hash of the test program>"', text)
    return text


def differences(actual: dict, golden: dict) -> list:
    """Unified diffs (a few lines each) of every file that differs, is missing or is extra."""
    out = []
    for path in sorted(set(actual) | set(golden)):
        a, g = _comparable(path, actual.get(path)), _comparable(path, golden.get(path))
        if a == g:
            continue
        if g is None:
            out.append(f"{path}: not in the golden files")
        elif a is None:
            out.append(f"{path}: golden file not produced any more")
        else:
            diff = difflib.unified_diff(g.splitlines(), a.splitlines(), f"golden/{path}", f"now/{path}", lineterm="", n=1)
            out.append("\n".join(itertools.islice(diff, 12)))
    return out


def update(actual: dict):
    for path, text in actual.items():
        target = GOLDEN / path
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(text)
    for path in set(expected()) - set(actual):
        (GOLDEN / path).unlink()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--update", action="store_true", help="rewrite the golden files from the current code")
    args = ap.parse_args(argv)
    actual = {**derivations(), **generated()}
    if args.update:
        update(actual)
        print(f"wrote {len(actual)} golden files under {GOLDEN}")
        return 0
    diffs = differences(actual, expected())
    for d in diffs:
        print(d)
    print(f"{len(actual)} files, {len(diffs)} differ")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
