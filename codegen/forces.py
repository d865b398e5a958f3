"""The force stage of a posture evaluator: the contact forces in the generated C.

``ForceStage`` holds what the C needs beside the blocks: the contacts' margins (the rows of
``forces.constraints``, fixed at generation: linear rows G f + h >= 0 and, for exact cones, one
second-order cone per contact), the sizes, and the objective. The C (templates/forces.c.j2)
finds the basis E of range R_f within ker G_b (a stance's base grasp matrix; a grasp's G, the
stage's ``G_b`` naming the output) by QR with column pivoting, then solves ``min_norm`` over
pyramids (a quadratic program) with DAQP, vendored in codegen/vendor/daqp with its licence and
provenance (DAQP_SOURCE.md: the files prefixed daqp_) and copied into the folder, and every other
pair (exact cones; ``margin``, a linear program over pyramids) with the dense interior point of
templates/_cones.c.j2, which the folder carries as its own code.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fundamental import checks
from fundamental.core.tolerance import FEASIBILITY_RTOL, RANK_RTOL
from fundamental.errors import ParameterError
from fundamental.templating import render

VENDOR = Path(__file__).with_name("vendor") / "daqp"
OBJECTIVES = ("min_norm", "margin")
CONES = ("exact", "inner", "outer")
ALIASES = {"pyramid": "inner"}  # the command line's word: the inner pyramid, safe (inside the cone)
FACETS = 4  # a pyramid's facets unless given
MAX_FACETS = 64  # forces.constraints.MAX_FACETS (codegen does not import the analysis: a test keeps them equal)


@dataclass(frozen=True)
class ForceStage:
    """The force problem of a generated posture evaluator (see the module): the kinematics'
    ``problem`` (objective, cone, facets, the margins G f + h >= 0 and their labels, its
    reference solve), the sizes, and the evaluator's outputs that hold R_f and the equilibrium
    block (n_w x n_f: a stance's G_b, a grasp's G)."""
    problem: object
    n_f: int
    n_q: int
    n_w: int
    R_f: str = "R_f"  # the evaluator's output that holds M[f, q_r] (or M[f, sigma_r])
    G_b: str = "block_G_b"  # the evaluator's output that holds the equilibrium block

    objective = property(lambda self: self.problem.objective)
    cone = property(lambda self: self.problem.cone)
    facets = property(lambda self: self.problem.facets)
    G = property(lambda self: self.problem.G)
    h = property(lambda self: self.problem.h)
    labels = property(lambda self: tuple(self.problem.labels))
    cones = property(lambda self: tuple(self.problem.cones))

    @property
    def m(self) -> int:
        """Rows of G: the linear margins."""
        return self.G.shape[0]

    @property
    def solver(self) -> str:
        """``daqp`` (a quadratic program over pyramids) or ``ipm`` (the interior point: exact
        cones, or the margin's linear program)."""
        return "daqp" if self.cone != "exact" and self.objective == "min_norm" else "ipm"

    def rows(self) -> tuple:
        """Every row the C reads, (C, h, cone_start): the linear margins, then per cone its head
        c0 (offset h0) and its tail T (offset 0); cone k's rows cone_start[k] .. cone_start[k+1]-1."""
        C, h, start = [self.G], [self.h], [self.m]
        for c0, h0, T in self.cones:
            C += [c0[None], T]
            h += [[h0], np.zeros(T.shape[0])]
            start.append(start[-1] + 1 + T.shape[0])
        return np.vstack(C), np.concatenate(h), start

    def manifest(self) -> dict:
        """What the loader needs of the force stage (the manifest's ``forces``; the loader checks
        it against the header, ``build.check_force_header``)."""
        return {"objective": self.objective, "cone": self.cone, "facets": self.facets, "n_f": self.n_f,
                "n_q": self.n_q, "n_w": self.n_w, "rows": len(self.labels), "R_f": self.R_f, "G_b": self.G_b,
                "margins": list(self.labels), "solver": self.solver,
                "sources": sources() if self.solver == "daqp" else []}

    def context(self) -> dict:
        """What the templates read (``forces``)."""
        from .emit import c_array  # (emit renders this stage: imported here, not at the top)

        kinds = dict.fromkeys(re.sub(r"\s*\d+$", " k", label.split(": ", 1)[-1]) for label in self.labels)
        C, h, cone_start = self.rows()
        rows, cols = np.nonzero(C)  # by rows: np.nonzero walks the matrix in C order
        start = np.searchsorted(rows, np.arange(C.shape[0] + 1))
        cones = "exact friction cones" if self.cone == "exact" else f"{self.cone} pyramids of {self.facets} facets"
        return dict(R_f=self.R_f, G_b=self.G_b, objective=self.objective, cone=self.cone, facets=self.facets,
                    n_f=self.n_f, n_q=self.n_q, n_w=self.n_w, m=self.m, m_all=C.shape[0], n_cones=len(self.cones),
                    n_margins=len(self.labels), n_x=self.n_f + 1, solver=self.solver,
                    cone_start=", ".join(map(str, cone_start)), n_cols=max(self.n_q, self.n_w),
                    G_start=", ".join(map(str, start)), G_col=", ".join(map(str, cols)) or "0",
                    G_val=c_array(C[rows, cols]), h=c_array(h), h_max=repr(float(np.abs(h).max(initial=0.0))),
                    contacts=self.problem.contact_bounds(), rows_text=f"{cones}; per contact {', '.join(kinds)}",
                    groups=groups(C, cone_start))


def groups(C, cone_start) -> dict:
    """The rows' blocks by contact, for the interior point's normal matrix in f (templates/_cones.c.j2):
    the components joined by a row or a cone (a contact's), each group's components (``start``,
    ``comp``: group g's are comp[start[g] .. start[g + 1] - 1], ascending, groups by their first),
    ``size`` (the largest group), per row its group and its coefficients on the group's components
    (``local``: ``size`` a row, zeros past the group's own), ``cone_rows`` (the most rows of a cone);
    ``uniform``: every group ``size`` components, group g's from g * size; ``cones_uniform``: every
    cone ``cone_rows`` rows (the C's loops then run to sizes known at compile time); the rows' nonzeros
    padded to ``nnz`` a row (``pad_col``, ``pad_val``: zeros after a row's own)."""
    from .emit import c_array

    n_rows, n_f = C.shape
    parent = list(range(n_f))

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    blocks = [[i] for i in range(cone_start[0])] + [list(range(a, b)) for a, b in zip(cone_start[:-1], cone_start[1:], strict=True)]
    for block in blocks:
        cols = np.nonzero(C[block].any(axis=0))[0]
        for c in cols[1:]:
            parent[root(c)] = root(cols[0])
    members = {}
    for c in range(n_f):
        members.setdefault(root(c), []).append(c)
    order = sorted(members.values())
    of = {c: g for g, comps in enumerate(order) for c in comps}
    size = max(len(comps) for comps in order)
    local = np.zeros((n_rows, size))
    row_group = []
    for i in range(n_rows):
        cols = np.nonzero(C[i])[0]
        g = of[cols[0]] if len(cols) else 0
        row_group.append(g)
        for c in cols:
            local[i, order[g].index(c)] = C[i, c]
    nnz = max(1, max(np.count_nonzero(row) for row in C) if n_rows else 1)
    pad_col, pad_val = np.zeros((n_rows, nnz), dtype=int), np.zeros((n_rows, nnz))
    for i in range(n_rows):
        cols = np.nonzero(C[i])[0]
        pad_col[i, : len(cols)], pad_val[i, : len(cols)] = cols, C[i, cols]
    start = np.cumsum([0] + [len(comps) for comps in order])
    contiguous = all(comps == list(range(comps[0], comps[0] + len(comps))) for comps in order)
    cone_rows = [b - a for a, b in zip(cone_start[:-1], cone_start[1:], strict=True)]
    return dict(n=len(order), size=size, start=", ".join(map(str, start)),
                comp=", ".join(str(c) for comps in order for c in comps), row_group=", ".join(map(str, row_group)),
                local=c_array(local), contiguous=contiguous,
                uniform=contiguous and all(len(comps) == size for comps in order),
                cone_rows=max(cone_rows, default=1), cones_uniform=len(set(cone_rows)) <= 1, nnz=nnz,
                pad_col=", ".join(map(str, pad_col.ravel())) or "0", pad_val=c_array(pad_val))


def options(forces, cone: str | None, facets: int | None, kinematics, inputs=(), **friction) -> dict | None:
    """The force stage's options, checked before any work (None without ``forces``; ``cone`` and
    ``facets`` are checked either way, as every argument is; None: the defaults, inner pyramids of
    ``FACETS`` facets), with what the kinematics say of it (``PostureBlocks.force_options``: the
    equilibrium block, the reference of R_f from the canonical form's ``inputs``, a grasp's
    ``friction``: mu, f_min, torsion, f_max). Nothing given is ignored: cone, facets or friction
    without ``forces``, facets with exact cones are refused."""
    if forces == "barrier":
        raise ParameterError(f"forces: 'barrier' is not generated in C; the force stage offers {OBJECTIVES}")
    if cone is not None:
        cone = ALIASES.get(checks.choice(cone, "cone", (*CONES, *ALIASES)), cone)
    if facets is not None:
        facets = checks.count(facets, "facets", least=3, most=MAX_FACETS)
    given = [k for k, v in (("cone", cone), ("facets", facets), *friction.items()) if v is not None]
    if forces is None:
        if given:
            raise ParameterError(f"{', '.join(given)}: options of the force stage; give forces= too")
        return None
    if cone == "exact" and facets is not None:
        raise ParameterError(f"facets: the facets of a friction pyramid ({facets} given); cone='exact' has none")
    cone, facets = cone or "inner", facets or FACETS
    objective = checks.choice(forces, "forces", OBJECTIVES)
    if kinematics is None or getattr(kinematics, "kind", None) not in ("humanoid", "grasp"):
        raise ParameterError("forces: the force stage is generated for a posture evaluator (kinematics of a Stance "
                             "or a Grasp)")
    return {"objective": objective, "cone": cone, "facets": facets,
            **kinematics.force_options(inputs, objective=objective, **friction)}


def check_name(name: str):
    """An evaluator name whose files would not be DAQP's (the folder carries daqp*.c and .h)."""
    taken = {n.rsplit(".", 1)[0] for n in vendored_names()}
    mine = {name, f"{name}_forces", f"test_{name}", f"test_{name}_forces", f"bench_{name}"}
    if taken & mine:
        raise ParameterError(f"name {name!r}: the force stage's folder carries DAQP's {sorted(taken & mine)} files; "
                             f"choose a name whose files differ (not daqp, daqp_api, ...)")


def needs(outputs, blocks, equilibrium: str = "G_b", command: str = "q_r") -> tuple:
    """The outputs and blocks with what the force stage reads added: the map R_f = M[f, command]
    and the equilibrium block (G_b; a grasp's G) (documented in ``codegen.generate``)."""
    blocks = tuple(blocks) if equilibrium in blocks else (*blocks, equilibrium)
    if outputs in (None, "named", "all"):
        return outputs, blocks  # both hold f:q_r when the model has it (checked on the spec)
    items = [o.strip() for o in outputs.split(",")] if isinstance(outputs, str) else list(outputs)
    pairs = {(i.partition(":")[0], i.partition(":")[2]) if isinstance(i, str) else tuple(i) for i in items}
    return (items if ("f", command) in pairs else [*items, f"f:{command}"]), blocks


def stage(spec, kinematics, chosen: dict) -> ForceStage:
    """The force stage of a posture evaluator's spec: the margins of its contacts, from the
    kinematics (``PostureBlocks.force_problem``: codegen does not read the robot itself)."""
    command, equilibrium = chosen.get("command", "q_r"), chosen.get("equilibrium", "G_b")
    R_f = next((o for o in spec.outputs if (o.out, o.inp) == ("f", command)), None)
    if R_f is None:
        raise ParameterError(f"forces: the force stage reads R_f = M[f, {command}], which {spec.title} does not have")
    G_b = next(o for o in spec.outputs if (o.out, o.inp) == (equilibrium, ""))
    problem = kinematics.force_problem(R_f.rows, chosen["objective"], chosen["cone"], chosen["facets"],
                                       **chosen.get("friction", {}))
    return ForceStage(problem, R_f.rows, R_f.cols, G_b.rows, R_f.name, G_b.name)


def reference(stage: ForceStage, f_0, R_f, G_b) -> tuple:
    """The Python path's optimum at the test posture (the problem's ``reference``, i.e.
    ``forces.ForceTracker``): the test program's expected forces and smallest margin."""
    f, margin, status, detail = stage.problem.reference(f_0, R_f, G_b)
    if status != "optimal":
        raise ParameterError(f"forces: the reference posture's force problem is {status} ({detail}); "
                             f"the test program needs a solved one")
    return f, margin


def files(name: str, stage: ForceStage, ctx: dict, expected: tuple) -> dict:
    """The force stage's files: its header, source and test program, and the vendored solver;
    ``expected``: the reference (f, margin) at the test posture."""
    from .emit import c_array

    ctx = dict(ctx, forces=stage.context(), rank_rtol=f"{RANK_RTOL:g}", feasibility_rtol=f"{FEASIBILITY_RTOL:g}",
               want_f=c_array(expected[0]), want_margin=repr(float(expected[1])))
    return {f"{name}_forces.h": render("forces.h.j2", **ctx), f"{name}_forces.c": render("forces.c.j2", **ctx),
            f"test_{name}_forces.c": render("test_forces.c.j2", **ctx), **(vendored() if stage.solver == "daqp" else {})}


def vendored() -> dict:
    """The vendored solver's files (sources, licence, provenance): name in the folder -> text."""
    return {p.name: p.read_text() for p in sorted(VENDOR.iterdir()) if p.is_file()}


def vendored_names() -> list:
    """The names of the vendored files (without reading them)."""
    return sorted(p.name for p in VENDOR.iterdir() if p.is_file())


def sources() -> list:
    """The vendored C sources a build compiles beside the evaluator's."""
    return [n for n in vendored_names() if n.endswith(".c")]
