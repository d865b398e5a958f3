"""``fundamental example``, ``tasks``, ``taxonomy`` and ``design``: the thesis grasp examples."""

from __future__ import annotations

import sys
import textwrap

from ..core.tolerance import RANK_RTOL
from .common import FRACTION, notation, notation_arg, out_dir, plot_target, stage


def cmd_example(args) -> int:
    """``fundamental example``: a thesis grasp example end to end."""
    from ..studies.grasp_report import run_example, symbolic_example, write_symbolic

    out = out_dir(args.out, force=args.force)
    names = notation(args)
    if args.symbolic:
        form = symbolic_example(args.name, progress=stage)
        if out is None:
            sys.stdout.write(form.text(names))
            return 0
        for path in write_symbolic(form, out, "fundamental " + " ".join(sys.argv[1:]), names):
            print(f"wrote {path}")
        return 0
    print(run_example(args.name, out, names))
    if args.out:
        print(f"wrote {args.out}/report.md and its figures")
    return 0


def cmd_tasks(args) -> int:
    """``fundamental tasks``: every named task of an example."""
    import numpy as np

    from ..analysis import tasks
    from ..studies import examples

    grasp = examples.load(args.name)
    if args.identity_synergies:  # one synergy per joint, each with its own stiffness
        kwargs = {"synergies": np.eye(grasp.n_q)}
        if args.name == "precision-grasp":
            kwargs["preload"] = None  # the reference case of docs/theory/tasks.md: 3 kinematic grasp displacements
        grasp = examples.load(args.name, **kwargs)
    params, system = grasp.parameters(), grasp.system()
    print(f"{grasp.name}: {system.title}; tolerance {args.rtol:g} (relative, scale-aware)")
    print("grasp classes: " + ", ".join(f"{k} {'yes' if yes else 'no'} (dim {d})"
                                        for k, (yes, d) in tasks.grasp_classes(params, args.rtol).items()))
    for name, t in tasks.all_named_tasks(system, params, args.rtol).items():
        print(f"\n{name}: {t}")
        if t.feasible:
            for v in (*t.nonzero, *[v for v in ("f", "u", "q") if v not in t.nonzero]):
                if v in t.basis:
                    block = np.array2string(np.asarray(t.basis[v], dtype=float), precision=3, suppress_small=True)
                    print(f"  {v}:\n" + textwrap.indent(block, "    "))
    return 0


def cmd_taxonomy(args) -> int:
    """``fundamental taxonomy``: the complete taxonomy of an example."""
    from ..analysis.taxonomy import taxonomy
    from ..figures import labyrinth
    from ..studies import examples

    plot = plot_target(args)
    grasp = examples.load(args.name)
    tax = taxonomy(grasp.system(), grasp.parameters(), progress=True)
    print(f"{grasp.name}: {tax.tested} patterns tested, {tax.pruned} pruned by the equations")
    for level in tax.levels:
        print(f"\n{level} level: {len(tax.feasible[level])} feasible patterns down to here; classes of its variables:")
        print(tax.table(level))
    if plot:
        labyrinth(tax, plot)
        print(f"\nwrote {plot}")
    return 0


def cmd_design(args) -> int:
    """``fundamental design``: gripper designs compared by their ellipsoids."""
    from ..studies.designs import compare_designs

    print(compare_designs(plot_target(args))[0])
    return 0


def add(sub):
    """Register the example, tasks, taxonomy, design subcommands."""
    e = sub.add_parser("example", help="run a thesis grasp example end to end")
    from ..studies.examples import EXAMPLES
    e.add_argument("name", choices=sorted(EXAMPLES))
    e.add_argument("--out", metavar="DIR", help="write report.md and figures there (a new or empty folder)")
    e.add_argument("--force", action="store_true", help="write into a folder that is not empty")
    e.add_argument("--symbolic", action="store_true",
                   help="the entry-level symbolic model: the named blocks in closed form in the example's symbols "
                        "(with --out: closed-forms.tex, a complete document; closed-forms-fragment.tex, "
                        "an align* to \\input; closed-forms.md)")
    notation_arg(e)
    e.set_defaults(func=cmd_example)

    t = sub.add_parser("tasks", help="every named manipulation task of an example: feasible, dimension, basis")
    t.add_argument("name", choices=sorted(EXAMPLES))
    t.add_argument("--rtol", type=FRACTION, default=RANK_RTOL, help=f"relative rank tolerance (default {RANK_RTOL:g})")
    t.add_argument("--identity-synergies", action="store_true",
                   help="one synergy per joint (S = I, k_sigma as in the example; the precision grasp without preload)")
    t.set_defaults(func=cmd_tasks)

    x = sub.add_parser("taxonomy", help="the complete taxonomy of zero / non-zero patterns of an example")
    x.add_argument("name", choices=sorted(EXAMPLES))
    x.add_argument("--plot", metavar="FILE", help="draw the taxonomic labyrinth (the suffix chooses the format: .png, .pdf, .svg, ...; none: PNG)")
    x.add_argument("--force", action="store_true", help="replace an existing --plot file")
    x.set_defaults(func=cmd_taxonomy)

    d = sub.add_parser("design", help="compare gripper designs (active surfaces, synergies) by their ellipsoids")
    d.add_argument("--plot", metavar="FILE", help="draw the ellipses side by side (the suffix chooses the format: .png, .pdf, .svg, ...; none: PNG)")
    d.add_argument("--force", action="store_true", help="replace an existing --plot file")
    d.set_defaults(func=cmd_design)
