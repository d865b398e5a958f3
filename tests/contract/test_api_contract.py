"""The Python API's contract, for every public callable of SURFACE, read from the modules (a
function added tomorrow is covered the day it lands, or test_every_public_callable_is_covered
fails): each parameter is fed the standard hostile set of its kind, and must answer with a
FundamentalError naming it, within a time bound, writing nothing.

A parameter's kind comes from its default (a float, an int, a bool, a string) or, for a required
one, from its fixture (FIXTURES, by parameter name, OVERRIDES by callable and name): a number, an
array (NaN, a complex, a boolean and a wrong-shaped one, text), an object of the toolkit (text,
a number). Parameters whose default is None take many kinds and are fed only what no kind
admits (see NONE_HOSTILE). Callables none of whose required arguments can be made are on EXEMPT,
with the reason; cases that fail today are on tests/contract/known_gaps.txt (strict xfail: a
gap that closes must leave the list).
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
           "fundamental.robots.closing", "fundamental.robots.dh", "fundamental.robots.mapping",
           "fundamental.robots.hand_motion", "fundamental.studies.grasp_planner", "fundamental.studies.sample_hands",
           "fundamental.checks", "fundamental.files"]

HOSTILE = {
    "float": [math.nan, math.inf, -math.inf, True, 1 + 2j, "3", None, 1e308],
    "int": [True, 2.5, "3", None, 10**12, -10**12],
    "bool": ["yes", 2, None],
    "str": ["", 123, None],
    "array": ["nan", "complex", "bool", "shape", "text"],
    "object": ["text", 3.5],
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
    "fundamental.robots.closing.close:hand": _two_fingers,
    "fundamental.robots.hand_motion.synergy_posture:grasp": lambda: __import__("fundamental").examples.load(
        "precision-grasp", synergies=np.eye(4)[:, :2]),
    "fundamental.robots.hand_motion.move_along_synergies:grasp": lambda: __import__("fundamental").examples.load(
        "precision-grasp", synergies=np.eye(4)[:, :2]),
    "fundamental.robots.closing.close:obj": lambda: __import__("fundamental.robots.objects", fromlist=["x"]).Sphere(
        pose=[0.0, 1.0, 0.0], radius=0.5),
    "fundamental.robots.closing.close:direction": lambda: [-1.0, 1.0],
    "fundamental.checks.real_array:value": lambda: [1.0],
    "fundamental.checks.real_scalar:value": lambda: 1.0,
    "fundamental.checks.positive:value": lambda: 1.0,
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
    "fundamental.checks.seed:value": lambda: 0,
    "fundamental.checks.number_text:value": lambda: "1.5",
    "fundamental.checks.reading_file:value": lambda: __file__,
    "fundamental.checks.reading_folder:value": lambda: os.path.dirname(__file__),
    **{f"fundamental.checks.{f}:name": lambda: "value" for f in ("real_array", "real_scalar", "positive", "count",
                                                                  "flag", "text", "choice", "identifier", "file_name",
                                                                  "path_text", "reading_file", "reading_folder",
                                                                  "number_text")},
    **{f"fundamental.files.{f}:name": lambda: "path" for f in ("target", "out_folder", "folder")},
}
#: parameters whose fixture is fed but not attacked: the name of a check, the message's label
NOT_ATTACKED = {"name", "what"}
#: the vocabulary and the writer are attacked on what they check, not on how they are told to
ONLY_ATTACKED = {"fundamental.checks": {"value", "path"}, "fundamental.files": {"path"}}
#: keyword arguments a callable needs beyond its required ones to reach its checks
EXTRA = {
    "codegen.generate": lambda: {"sizes": __import__("fundamental.analysis.verification", fromlist=["x"]).default_sizes(
        _cf().system), "out_dir": "gen"},
}

#: (callable, parameter, value) a parameter admits, with the reason
ADMITTED = {
    ("fundamental.sweeps.linspace", "start", "3"): "the command line's text: linspace parses it",
    ("fundamental.sweeps.linspace", "stop", "3"): "the command line's text: linspace parses it",
    ("fundamental.sweeps.linspace", "start", 1e308): "a finite end; the range's width is checked",
    ("fundamental.sweeps.linspace", "stop", 1e308): "a finite end; the range's width is checked",
    ("fundamental.checks.seed", "value", 10**12): "a seed goes up to 2^63 - 1, numpy's range",
    ("fundamental.analysis.manipulability.ellipsoid_of", "a", "shape"): "any matrix has one (a zero one's is empty)",
}

#: callables not attacked, with the reason
EXEMPT = {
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
UNCOVERED = {
    'fundamental.BlockSystem': ['variables', 'equations', 'parameters', 'blocks', 'default_inputs'],
    'fundamental.Chain': ['joints'],
    'fundamental.Grasp': ['contacts'],
    'fundamental.GraspContact': ['chain'],
    'fundamental.HumanoidContact': ['frame'],
    'fundamental.Parameter': ['rows', 'cols'],
    'fundamental.Stance': ['robot', 'contacts'],
    'fundamental.analysis.coincidence.coincide': ['grasp_cf', 'humanoid_cf'],
    'fundamental.analysis.forces.Constraints': ['h'],
    'fundamental.analysis.forces.ForceSet': ['C', 'd'],
    'fundamental.analysis.forces.constraints': ['n_f'],
    'fundamental.analysis.forces.with_columns': ['columns'],
    'fundamental.analysis.synergies.adaptive_maps': ['R', 'E'],
    'fundamental.analysis.synergies.equivalence': ['S', 'C_s', 'S_a', 'C_a'],
    'fundamental.analysis.synergies.same_controllable_subspaces': ['num_a', 'num_b'],
    'fundamental.analysis.taxonomy.forbidden': ['pattern', 'rows'],
    'fundamental.analysis.taxonomy.key': ['pattern'],
    'fundamental.analysis.taxonomy.unique_patterns': ['patterns', 'names'],
    'fundamental.analysis.verification.errors': ['ref'],
    'fundamental.figures.controllability': ['rows'],
    'fundamental.figures.ellipsoids': ['ellipsoids_by_design', 'planar'],
    'fundamental.figures.grasp_figure': ['analysis'],
    'fundamental.figures.grasp_figure_3d': ['analysis'],
    'fundamental.figures.labyrinth': ['tax'],
    'fundamental.figures.manifold_path': ['friction', 'out'],
    'fundamental.figures.manifold_plan': ['planned', 'out'],
    'fundamental.figures.manifold_regulation': ['run', 'out'],
    'fundamental.figures.push': ['rows', 'cones'],
    'fundamental.figures.save': ['fig'],
    'fundamental.figures.slope': ['mus', 'curves', 'table'],
    'fundamental.figures.sweep': ['table', 'metric'],
    'fundamental.models.Chains': ['root'],
    'fundamental.models.Contacts': ['side', 'body'],
    'fundamental.models.wholebody': ['bodies', 'contacts'],
    'fundamental.printing.latex': ['p'],
    'fundamental.robots.closing.Finger': ['joints'],
    'fundamental.robots.closing.closing_arguments': ['obj', 'direction'],
    'fundamental.robots.closing.grasp_arguments': ['planar'],
    'fundamental.robots.hand_motion.block_joints': ['joints'],
    'fundamental.robots.mapping.map_synergies': ['human', 'S_human', 'robot'],
    'fundamental.studies.grasp_planner.plan_grasps': ['obj', 'direction'],
}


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
