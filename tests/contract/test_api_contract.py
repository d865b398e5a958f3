"""The Python API's contract, for every public callable of SURFACE, read from the modules (a
function added tomorrow is covered the day it lands, or test_every_public_callable_is_covered
fails): each parameter is fed the standard hostile set of its kind, and must answer with a
FundamentalError naming it, within a time bound, writing nothing.

A parameter's kind comes from its default (a float, an int, a bool, a string) or, for a required
one, from its fixture (FIXTURES, by parameter name, OVERRIDES by callable and name): a number, an
array (NaN, a complex, a boolean and a wrong-shaped one, text), an object of the toolkit or a
list, tuple or dict (text, a number). Parameters whose default is None take many kinds and are
fed only what no kind admits (see NONE_HOSTILE). Callables none of whose required arguments
can be made are on EXEMPT, with the reason; cases that fail today are on
tests/contract/known_gaps.txt (strict xfail: a gap that closes must leave the list).
"""

from __future__ import annotations

import functools
import importlib
import inspect
import math
import os
import signal
from pathlib import Path

import numpy as np
import pytest

from fundamental.errors import FundamentalError

#: the public surface: modules whose __all__ (or, without one, public names defined there) is API
SURFACE = ["fundamental", "fundamental.manifold", "fundamental.sweeps", "fundamental.models", "codegen",
           "fundamental.analysis.forces", "fundamental.printing", "fundamental.analysis.tasks",
           "fundamental.analysis.taxonomy", "fundamental.analysis.manipulability", "fundamental.analysis.quality",
           "fundamental.analysis.synergies", "fundamental.analysis.verification", "fundamental.analysis.coincidence",
           "fundamental.figures", "fundamental.studies.examples", "fundamental.robots.objects",
           "fundamental.robots.closing", "fundamental.robots.link_geometry", "fundamental.robots.dh", "fundamental.robots.mapping",
           "fundamental.robots.hand_motion", "fundamental.studies.grasp_planner", "fundamental.studies.sample_hands",
           "fundamental.studies.grasp_synthesis", "fundamental.checks", "fundamental.files"]

HOSTILE = {
    "float": [math.nan, math.inf, -math.inf, True, 1 + 2j, "3", None, 1e308],
    "int": [True, 2.5, "3", None, 10**12, -10**12],
    "bool": ["yes", 2, None],
    "str": ["", 123, None],
    "array": ["nan", "complex", "bool", "shape", "text"],
    "object": ["text", 3.5],
    "container": ["text", 3.5],
}
NONE_HOSTILE = [1 + 2j, math.nan]  # a parameter whose default is None: no kind admits these
TIME_BOUND = 30
GAPS = Path(__file__).with_name("known_gaps.txt")


@functools.lru_cache(maxsize=None)
def _precision():
    from fundamental.studies import examples
    return examples.load("precision-grasp")


@functools.lru_cache(maxsize=None)
def _cf():
    import fundamental as F
    return F.canonical_form(_precision().system())


@functools.lru_cache(maxsize=None)
def _eqs():
    from fundamental.manifold import EquilibriumEquations
    return EquilibriumEquations(_precision())


def _two_fingers():
    """Two planar one-link fingers about a circle between them (tests/robots/test_closing.py)."""
    from fundamental.robots.hands import Chain, ChainSet, revolute
    return ChainSet([Chain(n, [revolute((x, 0.0))], points=((x, 0.0, 0.0), (x, 2.0, 0.0)))
                     for n, x in (("left", -1.0), ("right", 1.0))], planar=True)


@functools.lru_cache(maxsize=None)
def _stance():
    from fundamental.robots.humanoid import Humanoid
    robot = Humanoid("talos")
    return robot.stance(robot.contact_set(["feet"]))


@functools.lru_cache(maxsize=None)
def _spatial():
    """Three fingers on a sphere at their fingertips (a spatial grasp of chains with link points)."""
    from fundamental.studies import sample_hands
    q_ref = np.array([0.6, 0.5, 0.0, 0.6, 0.5, 0.0, 0.6, 0.5])  # tests/studies/test_sample_hands.py: J of full rank
    return sample_hands.fingertip_sphere_grasp(sample_hands.three_fingered_chains(q_ref), "spatial")


@functools.lru_cache(maxsize=None)
def _analysis(spatial: bool = False):
    """What studies.grasp_report.analyse gives the grasp figures (without the dense check)."""
    import fundamental as F
    from fundamental.studies.grasp_report import Analysis
    g = _spatial() if spatial else _precision()
    params, cf = g.parameters(), _cf() if not spatial else F.canonical_form(g.system())
    return Analysis("fixture", g, params, cf, cf.evaluate(params), 0.0)


@functools.lru_cache(maxsize=None)
def _numeric():
    return _cf().evaluate(_precision().parameters())


@functools.lru_cache(maxsize=None)
def _coinciding():
    """The forms coincide() compares: a rigid grasp and a rigid humanoid without geometric terms."""
    import fundamental as F
    return (F.canonical_form(F.models.grasp("rigid", preload=False)),
            F.canonical_form(F.models.humanoid("rigid", geometric=False, com=False)))


def _records():
    """A continuation path, a planned path and a regulation run at the reference (the manifold figures)."""
    from fundamental.manifold import Path, PlannedPath, Regulation
    ref = _eqs().reference()
    return {"path": Path([0.0, 1.0], [ref, ref], [], "complete"),
            "planned": PlannedPath([ref, ref], np.zeros(2), np.ones(2), "Exact solution", 0.0, 1e-9),
            "run": Regulation([ref, ref], [1.0, 0.1], [0.0, 0.0], "reached")}


@functools.lru_cache(maxsize=None)
def _paradigmatic():
    import warnings

    from fundamental.studies import examples
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return examples.load("paradigmatic-hand", synergies=2)


@functools.lru_cache(maxsize=None)
def _setup():
    from fundamental.studies.grasp_synthesis import hand_setup
    return hand_setup("allegro")


@functools.lru_cache(maxsize=None)
def _allegro():
    from fundamental.robots.urdf import UrdfHand
    return UrdfHand(robot="allegro_right_hand")


def _figure():
    return __import__("fundamental.figures", fromlist=["x"]).pyplot().figure()


#: valid arguments by parameter name, each a function (made only when a case needs it)
FIXTURES = {
    "grasp": _precision,
    "stance": _stance,
    "fs": lambda: __import__("fundamental.analysis.forces", fromlist=["x"]).rigid_set(_stance()),
    "cone": lambda: "inner",
    "objective": lambda: "min_norm",
    "system": lambda: _precision().system(),
    "params": lambda: _precision().parameters(),
    "cf": _cf,
    "eqs": _eqs,
    "design": lambda: __import__("fundamental.sweeps", fromlist=["Design"]).Design("precision-tasks"),
    "problem": lambda: "precision-tasks",
    "sizes": lambda: {"n_c": 2, "n_q": 2, "n_s": 1},
    "rng": lambda: np.random.default_rng(0),
    "mu": lambda: 0.5,
    "G": lambda: _precision().grasp_matrix(),
    "J": lambda: _precision().jacobian(),
    "K_q": lambda: np.eye(4),
    "A": lambda: np.eye(4)[:, :2],
    "B": lambda: np.eye(4)[:, :2],
    "target": lambda: {"q_r": np.full(4, 0.05)},
    "start": lambda: _eqs().reference(),
    "pose": lambda: _eqs().reference().pose,
    "goal_pose": lambda: _eqs().reference().pose,
    "half": lambda: np.array([0.05, 0.05, 0.005]),  # a Palm's half extents (m)
    "chains": lambda: __import__("fundamental.studies.sample_hands", fromlist=["x"]).three_fingered_chains(),
    "points": lambda: np.array([[1.0, 0, 0], [0, 1.0, 0], [-1.0, 0, 0], [0, 0, 1.0]]),
    "sigma": lambda: np.zeros(2),
    "a": lambda: 0.3,
    "v": lambda: np.array([1.0, 2.0, 2.0]),
    "axis": lambda: (0.0, 0.0, 1.0),
    "point": lambda: (0.0, 0.0, 0.0),
    "kind": lambda: "revolute",
    "title": lambda: "fixture",
    "name": lambda: "fixture",
    "fmt": lambda: "latex",
    "data": lambda: "text",
    "size": lambda: 2,
    "model": _precision,
    "hand": lambda: _precision().hand if hasattr(_precision(), "hand") else None,
    "out_dir": lambda: "out",
    "path": lambda: "out.png",
    "out": lambda: "out.png",
    "analysis": _analysis,
    "obj": lambda: __import__("fundamental.robots.objects", fromlist=["x"]).Sphere(pose=[0.0, 1.0, 0.0], radius=0.5),
    "direction": lambda: np.array([-1.0, 1.0]),
    "planar": lambda: True,
}
#: by "module.name:parameter", where a name means something else there
OVERRIDES = {
    "fundamental.studies.examples.load:name": lambda: "precision-grasp",
    "fundamental.sweeps.problem:name": lambda: "precision-tasks",
    "fundamental.sweeps.linspace:name": lambda: "axis",
    "fundamental.sweeps.linspace:start": lambda: 0.0,
    "fundamental.sweeps.linspace:stop": lambda: 1.0,
    "fundamental.sweeps.linspace:num": lambda: 3,
    "fundamental.studies.sample_hands.fingertip_sphere_grasp:name": lambda: "grasp",
    "fundamental.robots.dh.dh:name": lambda: "finger",
    "fundamental.robots.dh.dh:rows": lambda: [(0.0, 1.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0)],
    "fundamental.robots.dh.forward:rows": lambda: [(0.0, 1.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0)],
    "fundamental.robots.dh.dh_transform:alpha": lambda: 0.1,
    "fundamental.robots.dh.dh_transform:theta": lambda: 0.2,
    "fundamental.robots.dh.dh_transform:d": lambda: 0.3,
    "fundamental.analysis.verification.compare:n": lambda: 1,
    "fundamental.analysis.forces.tangents:n": lambda: np.array([0.0, 0.0, 1.0]),
    "fundamental.analysis.quality.cone_edges:normal": lambda: np.array([0.0, 0.0, 1.0]),
    "fundamental.analysis.quality.cone_edges:k": lambda: 4,
    "fundamental.analysis.quality.cone_edges:planar": lambda: False,
    "fundamental.analysis.quality.hand_object_jacobian:J": lambda: _precision().jacobian(),
    "fundamental.analysis.manipulability.ellipsoid_of:a": lambda: np.eye(3),
    "fundamental.analysis.manipulability.ellipsoid_of:kind": lambda: "compliance",
    "fundamental.robots.hand_motion.synergy_posture:grasp": lambda: __import__("fundamental").examples.load(
        "precision-grasp", synergies=np.eye(4)[:, :2]),
    "fundamental.robots.hand_motion.move_along_synergies:grasp": lambda: __import__("fundamental").examples.load(
        "precision-grasp", synergies=np.eye(4)[:, :2]),
    "codegen.compile_function:fn": lambda: __import__("fundamental.manifold", fromlist=["x"]).chart_function(_eqs()),
    "codegen.compile_function:work_dir": lambda: "work",
    "fundamental.checks.real_array:value": lambda: [1.0],
    "fundamental.checks.bounded_array:value": lambda: [1.0],
    "fundamental.checks.real_scalar:value": lambda: 1.0,
    "fundamental.checks.positive:value": lambda: 1.0,
    "fundamental.checks.friction:value": lambda: 0.5,
    "fundamental.checks.count:value": lambda: 1,
    "fundamental.checks.flag:value": lambda: True,
    "fundamental.checks.text:value": lambda: "x",
    "fundamental.checks.choice:value": lambda: "a",
    "fundamental.checks.choice:known": lambda: ("a", "b"),
    "fundamental.checks.identifier:value": lambda: "x",
    "fundamental.checks.file_name:value": lambda: "x",
    "fundamental.checks.path_text:value": lambda: "x",
    **{f"fundamental.analysis.forces.{f}:contacts": lambda: _stance().contacts
       for f in ("optimize", "constraints", "ForceTracker")},
    "fundamental.checks.length:value": lambda: 1.0,
    "fundamental.checks.point:value": lambda: [0.0, 0.0, 0.0],
    "fundamental.checks.placement:value": lambda: [0.0, 0.0, 0.0],
    "fundamental.checks.rigid_transform:value": lambda: np.eye(4),
    "fundamental.checks.rotation:value": lambda: np.eye(3),
    "fundamental.checks.seed:value": lambda: 0,
    "fundamental.checks.number_text:value": lambda: "1.5",
    "fundamental.checks.reading_file:value": lambda: __file__,
    "fundamental.checks.reading_folder:value": lambda: os.path.dirname(__file__),
    "fundamental.checks.figure_format:value": lambda: "figure.png",
    "fundamental.checks.figure_format:name": lambda: "value",
    "fundamental.checks.latex_math:value": lambda: "x",
    "fundamental.checks.symbol_text:value": lambda: "x",
    "fundamental.checks.progress:value": lambda: print,  # no kind of HOSTILE: tests/cli/test_progress.py attacks it
    **{f"fundamental.checks.{f}:name": lambda: "value" for f in ("real_array", "real_scalar", "positive", "count",
                                                                  "flag", "text", "choice", "identifier", "file_name",
                                                                  "path_text", "reading_file", "reading_folder",
                                                                  "number_text", "bounded_array", "rotation")},
    **{f"fundamental.files.{f}:name": lambda: "path" for f in ("target", "out_folder", "folder")},
    # the constructors of models and hands, from the precision grasp, a spatial one and the TALOS stance
    **{f"fundamental.BlockSystem:{f}": (lambda f=f: getattr(_precision().system(), f))
       for f in ("variables", "equations", "parameters", "blocks", "default_inputs")},
    "fundamental.Parameter:rows": lambda: 2,
    "fundamental.Parameter:cols": lambda: 3,
    "fundamental.Chain:joints": lambda: [__import__("fundamental").revolute((0.0, 0.0))],
    "fundamental.Grasp:chains": lambda: _spatial().chains,
    "fundamental.Grasp:contacts": lambda: [__import__("dataclasses").replace(c) for c in _spatial().contacts],
    "fundamental.GraspContact:chain": lambda: "index",
    "fundamental.HumanoidContact:frame": lambda: "left_sole_link",
    "fundamental.Stance:robot": lambda: _stance().robot,
    "fundamental.Stance:contacts": lambda: _stance().robot.contact_set(["soles"]),
    "fundamental.models.Chains:root": lambda: "palm",
    "fundamental.models.Contacts:side": lambda: "hand",
    "fundamental.models.Contacts:body": lambda: "object",
    "fundamental.models.wholebody:bodies": lambda: [
        __import__("fundamental.models.wholebody", fromlist=["x"]).Body("palm", floating=False),
        __import__("fundamental.models.wholebody", fromlist=["x"]).Body("object")],
    "fundamental.models.wholebody:chains": lambda: [__import__("fundamental").models.Chains("hand", "palm")],
    "fundamental.models.wholebody:contacts": lambda: [__import__("fundamental").models.Contacts("c", "hand", "object")],
    "fundamental.robots.closing.Finger:joints": lambda: np.arange(2),
    "fundamental.robots.hand_motion.block_joints:joints": lambda: [0],
    # fixtures that were not valid arguments there (the cases attacked a call that failed anyway)
    "fundamental.random_params:sizes": lambda: {"n_c": 4, "n_q": 4},
    "fundamental.robots.mapping.fingertips:hand": lambda: _paradigmatic().hand,
    "fundamental.studies.examples.allegro_synergies:hand": lambda: _allegro(),
    "fundamental.manifold.regulate:target": lambda: _eqs().compliance(_eqs().evaluated(_eqs().reference())),
    # analyses
    "fundamental.analysis.coincidence.coincide:grasp_cf": lambda: _coinciding()[0],
    "fundamental.analysis.coincidence.coincide:humanoid_cf": lambda: _coinciding()[1],
    "fundamental.analysis.forces.constraints:n_f": lambda: _stance().n_c,
    "fundamental.analysis.forces.with_columns:columns": lambda: np.zeros((_stance().n_c, 1)),
    "fundamental.analysis.synergies.adaptive_maps:R": lambda: np.ones((1, 4)),
    "fundamental.analysis.synergies.adaptive_maps:E": lambda: np.eye(4),
    "fundamental.analysis.synergies.equivalence:J": lambda: _precision().jacobian(),
    **{f"fundamental.analysis.synergies.equivalence:{f}": (lambda: np.eye(4)[:, :2]) for f in ("S", "S_a")},
    **{f"fundamental.analysis.synergies.equivalence:{f}": (lambda: 0.1 * np.eye(4)) for f in ("C_s", "C_a")},
    "fundamental.analysis.synergies.same_controllable_subspaces:num_a": _numeric,
    "fundamental.analysis.synergies.same_controllable_subspaces:num_b": _numeric,
    "fundamental.analysis.taxonomy.forbidden:pattern": lambda: {"w_e": False, "u": True},
    "fundamental.analysis.taxonomy.forbidden:rows": lambda: [{"w_e": True, "u": False}],
    "fundamental.analysis.taxonomy.key:pattern": lambda: {"w_e": False, "u": True},
    "fundamental.analysis.taxonomy.unique_patterns:patterns": lambda: [{"w_e": False, "u": True}],
    "fundamental.analysis.taxonomy.unique_patterns:names": lambda: ["w_e", "u"],
    "fundamental.analysis.verification.errors:a": _numeric,
    "fundamental.analysis.verification.errors:ref": _numeric,
    "fundamental.printing.latex:p": lambda: _cf().named_poly("grasp_compliance"),
    # the hands being closed: two planar fingers about a circle between them
    **{f"fundamental.{f}:hand": _two_fingers for f in ("robots.closing.close", "robots.closing.closing_arguments",
                                                       "robots.closing.grasp_arguments",
                                                       "studies.grasp_planner.plan_grasps")},
    "fundamental.robots.mapping.map_synergies:human": lambda: _paradigmatic().hand,
    "fundamental.robots.mapping.map_synergies:robot": lambda: _paradigmatic().hand,
    "fundamental.robots.mapping.map_synergies:S_human": lambda: _paradigmatic().synergies,
    # grasp synthesis: the flat Allegro hand's setup, a sphere, its first synergy
    **{f"fundamental.studies.grasp_synthesis.{f}:setup": _setup
       for f in ("object_pose", "make_object", "synergy_basis", "closing_direction", "ranked")},
    **{f"fundamental.studies.grasp_synthesis.frame_rotation:{f}": _setup for f in ("human", "robot")},
    **{f"fundamental.studies.grasp_synthesis.{f}:S": lambda: _setup().synergies[:, :1]
       for f in ("closing_direction", "ranked")},
    **{f"fundamental.studies.grasp_synthesis.{f}:kind": lambda: "sphere"
       for f in ("make_object", "plan", "compare_human")},
    "fundamental.studies.grasp_synthesis.ranked:obj": lambda: __import__(
        "fundamental.studies.grasp_synthesis", fromlist=["x"]).make_object(_setup(), "sphere"),
    "fundamental.studies.grasp_synthesis.plan:hand": lambda: "allegro",
    "fundamental.studies.grasp_synthesis.hand_setup:name": lambda: "allegro",
    "fundamental.studies.grasp_synthesis.synergy_basis:k": lambda: 1,
    "fundamental.studies.grasp_synthesis.rotation:r": lambda: np.array([0.1, 0.0, 0.0]),
    # the figures: the results they draw, small
    "fundamental.figures.grasp_figure_3d:analysis": lambda: _analysis(spatial=True),
    "fundamental.figures.hand_figure:grasp": _spatial,
    "fundamental.figures.labyrinth:tax": lambda: __import__("fundamental.analysis.taxonomy", fromlist=["x"]).Taxonomy(
        {"object": ["w_e", "u"]}, {"object": [{"w_e": False, "u": True}]}),
    "fundamental.figures.ellipsoids:ellipsoids_by_design": lambda: {"precision": __import__(
        "fundamental.analysis.manipulability", fromlist=["x"]).ellipsoids(_precision().system(), _precision().parameters())},
    "fundamental.figures.push:rows": lambda: [__import__("fundamental.studies.locomanipulation", fromlist=["x"]).Push(
        0.5, "rigid", "exact", 100.0, "slipping", None)],
    "fundamental.figures.push:cones": lambda: ("exact",),
    "fundamental.figures.controllability:rows": lambda: [__import__(
        "fundamental.studies.locomanipulation", fromlist=["x"]).Controllability("feet", 24, 18, 6, 8, 6, 9, 9)],
    "fundamental.figures.slope:mus": lambda: np.array([0.3, 0.5]),
    "fundamental.figures.slope:curves": lambda: {("exact", True): [10.0, 20.0]},
    "fundamental.figures.slope:table": lambda: np.array([[10.0, 12.0], [12.0, 20.0]]),
    "fundamental.figures.sweep:table": lambda: __import__("pandas").DataFrame(
        {"status": ["ok", "ok"], "dim_internal": [1.0, 2.0]}),
    "fundamental.figures.sweep:metric": lambda: "dim_internal",
    "fundamental.figures.manifold_path:path": lambda: _records()["path"],
    "fundamental.figures.manifold_path:friction": lambda: 0.5,
    "fundamental.figures.manifold_plan:planned": lambda: _records()["planned"],
    "fundamental.figures.manifold_regulation:run": lambda: _records()["run"],
    "fundamental.figures.save:fig": _figure,
}
#: parameters whose fixture is fed but not attacked: the name of a check, the message's label
NOT_ATTACKED = {"name", "what"}
#: the vocabulary and the writer are attacked on what they check, not on how they are told to
ONLY_ATTACKED = {"fundamental.checks": {"value", "path"}, "fundamental.files": {"path"}}
#: keyword arguments a callable needs beyond its required ones to reach its checks
EXTRA = {
    "fundamental.UrdfHand": lambda: {"robot": "allegro_right_hand"},
    "codegen.generate": lambda: {"sizes": __import__("fundamental.analysis.verification", fromlist=["x"]).default_sizes(
        _cf().system), "out_dir": "gen"},
}

#: (callable, parameter, value) a parameter admits, with the reason
ADMITTED = {
    ("fundamental.sweeps.linspace", "start", 1e308): "a finite end; the range's width is checked",
    ("fundamental.sweeps.linspace", "stop", 1e308): "a finite end; the range's width is checked",
    ("fundamental.checks.seed", "value", 10**12): "a seed goes up to 2^63 - 1, numpy's range",
    ("fundamental.analysis.manipulability.ellipsoid_of", "a", "shape"): "any matrix has one (a zero one's is empty)",
    ("fundamental.checks.real_array", "value", 3.5): "a number is an array of no dimensions unless told a shape",
    ("fundamental.checks.bounded_array", "value", 3.5): "a number is an array of no dimensions unless told a shape",
    ("fundamental.figures.manifold_path", "friction", None): "None: the path is drawn without friction margins",
    **{(f"fundamental.models.{c}", n, 123): "a size is a symbol's name or a positive integer"
       for c, n in (("Chains", "n_q"), ("Chains", "n_s"), ("Chains", "n_p"), ("Contacts", "n_c"))},
}

#: callables not attacked, with the reason
EXEMPT = {
    "fundamental.analysis.forces.ForceSet": "a result record rigid_set() / compliant_set() / with_columns() build; "
                                           "optimize() checks the one it is given",
    "fundamental.analysis.forces.Constraints": "a result record constraints() builds",
    "fundamental.manifold.Equilibrium": "a result record the solvers build",
    "fundamental.manifold.Path": "a result record the continuation builds",
    "fundamental.manifold.Event": "a result record the continuation builds",
    "fundamental.manifold.PlannedPath": "a result record the planner builds",
    "fundamental.manifold.Regulation": "a result record regulate() builds",
    "fundamental.analysis.taxonomy.Taxonomy": "a result record taxonomy() builds",
    "fundamental.analysis.tasks.Task": "a result record task() builds",
    "fundamental.analysis.verification.Report": "a result record compare() builds",
    "fundamental.analysis.forces.ForceResult": "a result record optimize() builds",
    "fundamental.analysis.forces.Tracked": "a result record ForceTracker builds",
    "fundamental.analysis.manipulability.Ellipsoid": "a result record ellipsoid_of() builds",
    "fundamental.analysis.quality.WrenchSpace": "a result record wrench_space() builds",
    "fundamental.studies.grasp_planner.Candidate": "a result record the planner builds",
    "fundamental.robots.closing.Closure": "a result record close() builds",
    "fundamental.robots.closing.FingerContact": "a result record close() builds",
    **{f"fundamental.robots.link_geometry.{n}": "close()'s link geometry, built on the arguments closing_arguments "
       "checked" for n in ("LinkGeometry", "UrdfGeometry", "CapsuleGeometry", "for_hand")},
    "fundamental.robots.link_geometry.Piece": "a record for_hand() builds",
    "fundamental.robots.link_geometry.Proximity": "a result record LinkGeometry.distance() builds",
    "fundamental.robots.mapping.SynergyMapping": "a result record map_synergies() builds",
    "fundamental.robots.mapping.VirtualSphere": "a result record virtual_sphere() builds",
    "fundamental.NumericForm": "a result record evaluate() builds",
    "fundamental.CanonicalForm": "built by canonical_form(), which checks its arguments",
    "fundamental.analysis.forces.phi": "the barrier's scalar function, called by barrier() on checked numbers",
    "fundamental.analysis.forces.barrier": "the inner loop of optimize(), which checks its arguments",
    "fundamental.analysis.forces.unit": "inside the optimizers' loops, on normals constraints() checked",
    "fundamental.analysis.forces.tangents": "inside the optimizers' loops, on normals constraints() checked",
    "fundamental.figures.pyplot": "takes no arguments",
    "fundamental.studies.examples.paradigmatic_hand": "takes no arguments",
    "fundamental.studies.grasp_synthesis.allegro_pregrasp": "takes no arguments",
    "fundamental.studies.grasp_synthesis.HandSetup": "a record hand_setup() builds",
    "fundamental.studies.grasp_synthesis.Plan": "a result record plan() builds",
    "fundamental.studies.grasp_synthesis.Comparison": "a result record compare_human() builds",
    **{f"fundamental.studies.grasp_synthesis.{f}": "formats a Plan that plan() built from checked arguments"
       for f in ("table", "grasps_csv", "contacts_csv")},
    **{f"fundamental.studies.grasp_synthesis.{f}": "formats a Comparison compare_human() built from checked "
                                                   "arguments" for f in ("comparison_table", "comparison_csv")},
    "fundamental.studies.grasp_synthesis.write_report": "writes a Plan plan() built; its folder goes through "
                                                        "files.folder (the refusals: tests/cli/test_grasp_plan.py)",
}
MODULE_EXEMPT = {"fundamental.errors": "exception classes"}


def _public() -> dict:
    out = {}
    for m in SURFACE:
        mod = importlib.import_module(m)
        names = getattr(mod, "__all__", None)
        for n in names or [n for n in dir(mod) if not n.startswith("_")]:
            obj = getattr(mod, n)
            if not (inspect.isfunction(obj) or inspect.isclass(obj)) or (names is None and obj.__module__ != m):
                continue
            if obj.__module__.split(".")[0] not in ("fundamental", "codegen") or obj.__module__ in MODULE_EXEMPT:
                continue
            if inspect.isclass(obj) and issubclass(obj, BaseException):
                continue
            out.setdefault(f"{m}.{n}", obj)
    return out


PUBLIC = _public()


def _parameters(obj):
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return []
    return [p for p in sig.parameters.values() if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]


def _fixture(qual: str, name: str):
    return OVERRIDES.get(f"{qual}:{name}") or FIXTURES.get(name)


def _kind(value) -> str | None:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "int"
    if isinstance(value, float):
        return "float"
    if isinstance(value, str):
        return "str"
    if isinstance(value, np.ndarray) and value.dtype.kind == "f":
        return "array"
    if type(value).__module__.split(".")[0] in ("fundamental", "codegen"):
        return "object"
    if isinstance(value, (list, tuple, dict)):
        return "container"
    return None


def _missing(qual, obj) -> list:
    return [p.name for p in _parameters(obj) if p.default is inspect.Parameter.empty and _fixture(qual, p.name) is None]


def _attacks(qual, obj):
    only = next((v for m, v in ONLY_ATTACKED.items() if qual.startswith(m + ".")), None)
    for p in _parameters(obj):
        if p.name in NOT_ATTACKED or (only is not None and p.name not in only):
            continue
        if p.default is inspect.Parameter.empty:
            kind = _kind(_fixture(qual, p.name)())
        elif p.default is None:
            kind = "none"
        else:
            kind = _kind(p.default)
        values = NONE_HOSTILE if kind == "none" else HOSTILE.get(kind, [])
        optional = "None" in str(p.annotation)
        for v in values:
            if v is None and optional:  # the annotation admits None (str | None)
                continue
            if v == "" and p.default == "":  # an empty default: empty is a value there
                continue
            if v == 1e308 and only is not None:  # the vocabulary takes any finite number unless told a range
                continue
            if (qual, p.name, v) in ADMITTED:
                continue
            if p.name == "seed" and v == 10**12:  # a seed goes to 2^63 - 1 (numpy's range): past it
                v = 2**64
            yield p.name, kind, v


def _label(v) -> str:
    return repr(v)[:14]


def _known_gaps() -> set:
    if not GAPS.exists():
        return set()
    return {line.strip() for line in GAPS.read_text().splitlines() if line.strip() and not line.startswith("#")}


KNOWN = _known_gaps()


def _cases():
    for qual, obj in sorted(PUBLIC.items()):
        if qual in EXEMPT or _missing(qual, obj):
            continue
        for name, kind, v in _attacks(qual, obj):
            case_id = f"{qual.removeprefix('fundamental.')}({name}={_label(v)})"
            marks = [pytest.mark.xfail(strict=True, reason="a known gap")] if case_id in KNOWN else []
            yield pytest.param(qual, name, kind, v, id=case_id, marks=marks)


CASES = list(_cases())


def test_every_public_callable_is_covered():
    """Every public callable is attacked, or EXEMPT with a reason, or UNCOVERED for the fixture it
    lacks: a new public function appears here the day it lands."""
    lacking = {q: _missing(q, o) for q, o in PUBLIC.items() if q not in EXEMPT and _missing(q, o)}
    new = {q: v for q, v in lacking.items() if q not in UNCOVERED}
    gone = set(UNCOVERED) - set(lacking)
    assert not new and not gone, (new, gone)


#: callables whose required arguments have no fixture yet (what they lack): kept equal to what
#: the coverage test finds, so that a new one is seen and one made coverable leaves the list
UNCOVERED: dict = {}


def test_known_gaps_name_real_cases():
    ids = {c.id for c in CASES}
    assert KNOWN <= ids, sorted(KNOWN - ids)[:10]


class _Timeout(BaseException):
    pass


def _alarm(signum, frame):
    raise _Timeout


def _hostile_array(base: np.ndarray, how: str):
    return {"nan": np.full_like(base, np.nan), "complex": base + 1j, "bool": np.ones(base.shape, bool),
            "shape": np.zeros(tuple(n + 1 for n in base.shape) or (2,)), "text": "1, 2"}[how]


@pytest.mark.parametrize("qual, param, kind, value", CASES)
def test_hostile_value_is_refused_by_name(qual, param, kind, value, tmp_path, monkeypatch):
    obj = PUBLIC[qual]
    kwargs = {p.name: _fixture(qual, p.name)() for p in _parameters(obj) if p.default is inspect.Parameter.empty}
    kwargs.update(EXTRA[qual]() if qual in EXTRA else {})
    if qual.startswith("fundamental.checks.") and "name" in inspect.signature(obj).parameters:
        kwargs["name"] = "value"  # the vocabulary's message names its label
    if kind == "array":
        value = _hostile_array(np.asarray(kwargs[param]), value)
    kwargs[param] = value
    monkeypatch.chdir(tmp_path)
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(TIME_BOUND)
    try:
        with pytest.raises(FundamentalError) as e:
            obj(**kwargs)
    except _Timeout:
        pytest.fail(f"no answer within {TIME_BOUND} s")
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    assert param in str(e.value), f"the message does not name {param}: {e.value}"
    assert not os.listdir(tmp_path), "the refusal wrote files"
