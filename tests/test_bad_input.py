"""Bad input, table-driven: one row per case over the Python API, the command line, codegen,
URDF hands and humanoids, grasps and force optimization. Each row asserts the error class of
the project's family and that the message names the field at fault."""

import re
import warnings
from functools import lru_cache

import numpy as np
import pytest

import codegen
import fundamental as F
from fundamental import forces
from fundamental.cli import main

SYS = F.models.grasp("soft_synergy_elastic", preload=True)
SIZES = {"n_c": 6, "n_q": 4, "n_s": 2}


@lru_cache(maxsize=None)
def cf():
    return F.canonical_form(SYS)


def params():
    return F.random_params(SYS, SIZES, np.random.default_rng(0))


def with_value(name, value):
    p = params()
    p[name] = value
    return p


def asym(n):
    a = np.eye(n)
    a[0, 1] = 0.5
    return a


# -- parameters: every value problem, on the closed forms and on the dense solve ------------------
VALUES = [
    ("1-D", lambda a: a[0], "expected a 2-D array"),
    ("3-D", lambda a: a[None], "expected a 2-D array"),
    ("rows", lambda a: np.zeros((a.shape[0] + 1, a.shape[1])), "shape|size conflict"),
    ("NaN", lambda a: np.where(np.eye(*a.shape, dtype=bool), np.nan, a), "non-finite"),
    ("inf", lambda a: np.full(a.shape, np.inf), "non-finite"),
    ("complex", lambda a: a + 1j, "complex numbers"),
    ("bool", lambda a: np.ones(a.shape, dtype=bool), "booleans"),
    ("text", lambda a: np.full(a.shape, "1.0"), "text"),
    ("None", lambda a: None, "objects|2-D|got None"),
    ("list of text", lambda a: [["x"] * a.shape[1]] * a.shape[0], "text"),
    ("ragged", lambda a: [[1.0] * a.shape[1], [1.0]], "rectangular"),
]
PARAM_ROWS = []
for pname in ("G", "J", "K_c", "Q"):
    for label, change, msg in VALUES:
        for path in ("evaluate", "dense"):
            PARAM_ROWS.append((f"{pname} {label} ({path})", pname, change, msg, path))
SPD_ROWS = [(f"{k} {label} ({path})", k, change, msg, path)
            for k in ("K_c", "K_q", "K_sigma")
            for label, change, msg in [("asymmetric", lambda a: asym(a.shape[0]), "symmetric"),
                                       ("indefinite", lambda a: -np.eye(a.shape[0]), "positive definite"),
                                       ("zero", lambda a: np.zeros_like(a), "positive definite")]
            for path in ("evaluate", "dense")]


@pytest.mark.parametrize("label, name, change, message, path", PARAM_ROWS + SPD_ROWS,
                         ids=[r[0] for r in PARAM_ROWS + SPD_ROWS])
def test_bad_parameter_values(label, name, change, message, path):
    p = params()
    p[name] = change(p[name])
    run = cf().evaluate if path == "evaluate" else (lambda q: F.numeric_canonical_form(SYS, q))
    with pytest.raises(F.ParameterError) as e:
        run(p)
    assert name in str(e.value) and re.search(message, str(e.value)), str(e.value)


# -- a general table: (id, call, error class, regex naming the field) ---------------------------
def _humanoid():
    return _talos()


@lru_cache(maxsize=None)
def _talos():
    return F.Humanoid("talos")


def _stance_feet():
    h = _talos()
    return h.stance(h.feet())


HC = F.HumanoidContact
FRAME = "left_sole_link"
flat_fs = None


def _fs():
    st = _stance_feet()
    return st, forces.rigid_set(st)


def _opt(**kw):
    st, fs = _fs()
    return forces.optimize(fs, st.contacts, **kw)


def _precision(**kw):
    return F.examples.load("precision-grasp", **kw)


ROWS = [
    # params containers and sizes
    ("params not a dict", lambda: cf().evaluate([1, 2]), F.ParameterError, "params must be a dict"),
    ("missing parameter", lambda: cf().evaluate({k: v for k, v in params().items() if k != "J"}), F.ParameterError,
     r"missing parameter\(s\) \['J'\]"),
    ("unknown parameter", lambda: cf().evaluate(dict(params(), X=np.eye(2))), F.ParameterError, r"unknown.*'X'"),
    ("size True", lambda: F.random_params(SYS, dict(SIZES, n_c=True), np.random.default_rng(0)), F.ParameterError,
     "size n_c must be a positive integer"),
    ("size text", lambda: F.random_params(SYS, dict(SIZES, n_c="12"), np.random.default_rng(0)), F.ParameterError,
     "size n_c"),
    ("size 2.5", lambda: F.random_params(SYS, dict(SIZES, n_c=2.5), np.random.default_rng(0)), F.ParameterError,
     "size n_c"),
    ("size 0", lambda: F.random_params(SYS, dict(SIZES, n_c=0), np.random.default_rng(0)), F.ParameterError, "n_c"),
    ("size negative", lambda: F.random_params(SYS, dict(SIZES, n_q=-3), np.random.default_rng(0)), F.ParameterError,
     "n_q"),
    ("size missing", lambda: F.random_params(SYS, {"n_c": 6}, np.random.default_rng(0)), F.ParameterError,
     "size n_[qs] is not given"),
    ("size unknown", lambda: F.random_params(SYS, dict(SIZES, n_x=3), np.random.default_rng(0)), F.ParameterError,
     "unknown size.*n_x"),
    ("size fixed", lambda: F.random_params(SYS, dict(SIZES, n_w=3), np.random.default_rng(0)), F.ParameterError,
     "n_w is fixed to 6"),
    # models
    ("levels None", lambda: F.models.grasp(None), F.ModelError, "level|stack"),
    ("unknown stack", lambda: F.models.grasp("soft"), F.ModelError, "unknown stack 'soft'"),
    ("unknown level", lambda: F.models.grasp(["elastic_joints", "magic"]), F.ModelError, "unknown level 'magic'"),
    ("level order", lambda: F.models.grasp(["synergy", "elastic_joints"]), F.ModelError, "elastic_joints"),
    ("level repeat", lambda: F.models.grasp(["synergy", "synergy"]), F.ModelError, "repeats"),
    ("n_w 5", lambda: F.models.grasp("elastic", n_w=5), F.ModelError, "n_w must be"),
    ("grasp size unknown", lambda: F.models.grasp("elastic", sizes={"n_x": 3}), F.ModelError, "unknown sizes"),
    ("grasp size 0", lambda: F.models.grasp("elastic", sizes={"n_c": 0}), F.ModelError, "n_c"),
    ("humanoid joints", lambda: F.models.humanoid("springy"), F.ModelError, "joints must be"),
    ("block size text", lambda: F.BlockSystem("t", [F.Variable("a", "n", "force")], [], {}, {}, ()), F.ModelError,
     "variable a: a size"),
    ("variable kind", lambda: F.BlockSystem("t", [F.Variable("a", 1, "speed")], [], {}, {}, ()), F.ModelError,
     "variable a: kind"),
    # inputs
    ("inputs text", lambda: F.canonical_form(SYS, "w_e"), F.InadmissibleInputs, "string"),
    ("inputs empty", lambda: F.canonical_form(SYS, ()), F.InadmissibleInputs, "non-empty"),
    ("inputs twice", lambda: F.canonical_form(SYS, ("w_e", "w_e")), F.InadmissibleInputs, "twice"),
    ("inputs size", lambda: F.canonical_form(SYS, ("w_e",)), F.InadmissibleInputs, "total size"),
    ("inputs unknown", lambda: F.canonical_form(SYS, ("w_e", "zz")), F.ModelError, "unknown variable 'zz'"),
    ("policy unknown", lambda: F.canonical_form(SYS, policies=["best"]), F.ModelError, "unknown pivot policy"),
    ("named unknown", lambda: cf().named("stiffness"), F.ModelError, "unknown named block 'stiffness'"),
    ("map pair", lambda: cf().map("f", "q"), F.ModelError, "'q' is not an input"),
    # no user text evaluated
    ("explicit text", lambda: F.canonical_form(F.models.grasp("elastic", preload=False, n_w=3)).explicit(
        {"G": [["__import__('os')"] * 4] * 3, "J": np.eye(4), "K_c": np.eye(4), "K_q": np.eye(4)}), F.ParameterError,
     r"G\[0, 0\]: .*text"),
    ("explicit not dict", lambda: cf().explicit([1]), F.ParameterError, "dict"),
    ("explicit missing", lambda: cf().explicit({"G": np.eye(2)}), F.ParameterError, "missing"),
    ("tasks exact text", lambda: F.tasks.grasp_classes({"G": [["1", "0"]], "J": [[1, 0], [0, 1]]}), F.ParameterError,
     r"G\[0, 0\].*text"),
    ("tasks rtol", lambda: F.tasks.task(SYS, params(), rtol=0), F.ParameterError, "tolerance must be positive"),
    ("tasks variable", lambda: F.tasks.task(SYS, params(), zero=["nope"]), F.ModelError, "unknown variable 'nope'"),
    ("tasks both", lambda: F.tasks.task(SYS, params(), zero=["f"], nonzero=["f"]), F.ModelError, "both zero"),
    ("compare n", lambda: F.verification.compare(cf(), 0), F.ParameterError, "at least 1"),
    ("compare tol", lambda: F.verification.compare(cf(), 1, tol=-1), F.ParameterError, "tolerance must be positive"),
    # codegen
    ("codegen name", lambda: codegen.generate(cf(), SIZES, name="1bad", out_dir="/tmp/never"), F.ParameterError,
     "not a valid C identifier"),
    ("codegen keyword", lambda: codegen.generate(cf(), SIZES, name="int", out_dir="/tmp/never"), F.ParameterError,
     "C identifier"),
    ("codegen sizes", lambda: codegen.generate(cf(), {"n_c": 6}, out_dir="/tmp/never"), F.ParameterError,
     "size n_[qs] is not given"),
    ("codegen structure name", lambda: codegen.generate(cf(), SIZES, structure={"X": "diagonal"}, out_dir="/tmp/never"),
     F.ParameterError, "unknown parameter 'X'"),
    ("codegen structure kind", lambda: codegen.generate(cf(), SIZES, structure={"K_c": "banded"}, out_dir="/tmp/n"),
     F.ParameterError, "K_c=.*unknown structure"),
    ("codegen structure square", lambda: codegen.generate(cf(), SIZES, structure={"G": "diagonal"}, out_dir="/tmp/n"),
     F.ParameterError, "G is not square"),
    ("codegen zero stiffness", lambda: codegen.generate(cf(), SIZES, structure={"K_c": "zero"}, out_dir="/tmp/n"),
     F.ParameterError, "K_c=zero"),
    ("codegen outputs", lambda: codegen.generate(cf(), SIZES, outputs=["f"], out_dir="/tmp/n"), F.ParameterError,
     "out:inp"),
    ("codegen outputs pair", lambda: codegen.generate(cf(), SIZES, outputs=["f:q"], out_dir="/tmp/n"),
     F.ParameterError, "f:q is not a map"),
    ("codegen outputs twice", lambda: codegen.generate(cf(), SIZES, outputs=["f:w_e", "f:w_e"], out_dir="/tmp/n"),
     F.ParameterError, "twice"),
    ("codegen shape", lambda: codegen.generate(cf(), SIZES, shape="xx", out_dir="/tmp/n"), F.ParameterError,
     "shape must be"),
    ("codegen no out", lambda: codegen.generate(cf(), SIZES), F.ParameterError, "out_dir is required"),
    ("codegen out file", lambda: codegen.generate(cf(), SIZES, out_dir="/etc/hostname"), F.ParameterError,
     "not a directory"),
    ("codegen foreign files", lambda: codegen.generate(cf(), SIZES, out_dir="/etc"), F.ParameterError,
     "holds files the generator did not write"),
    ("load no manifest", lambda: codegen.load("/tmp"), F.ParameterError, "no .fundamental-codegen.json"),
    # grasps
    ("grasp contact model", lambda: F.Grasp([F.Chain("a", [F.revolute((0, 0))])], [F.GraspContact(
        "a", 0, (1, 0), 0.0, "velcro")], planar=True), F.ModelError, "contact model 'velcro'"),
    ("grasp soft finger planar", lambda: F.Grasp([F.Chain("a", [F.revolute((0, 0))])], [F.GraspContact(
        "a", 0, (1, 0), 0.0, "soft_finger")], planar=True), F.ModelError, "soft_finger"),
    ("grasp chain unknown", lambda: F.Grasp([F.Chain("a", [F.revolute((0, 0))])], [F.GraspContact(
        "b", 0, (1, 0))], planar=True), F.ModelError, "no chain named 'b'"),
    ("grasp link", lambda: F.Grasp([F.Chain("a", [F.revolute((0, 0))])], [F.GraspContact(
        "a", 3, (1, 0))], planar=True), F.ModelError, "links 0..0, got link 3"),
    ("grasp no position", lambda: F.Grasp([F.Chain("a", [F.revolute((0, 0))])], [F.GraspContact("a", 0)],
                                          planar=True), F.ParameterError, "position is required"),
    ("grasp stiffness NaN", lambda: _precision(k_c=np.nan), F.ParameterError, "^k_c: expected a finite|contact 0 stiffness: non-finite"),
    ("grasp stiffness negative", lambda: _precision(k_c=-1.0), F.ParameterError,
     "^stiffness of contact on finger1: expected a positive"),
    ("grasp joint stiffness shape", lambda: _precision(k_q=np.ones(3)), F.ParameterError, "joint_stiffness"),
    ("grasp joint stiffness asym", lambda: _precision(k_q=asym(4)), F.ParameterError, "joint_stiffness.*symmetric"),
    ("grasp joint stiffness text", lambda: _precision(k_q="10"), F.ParameterError, "^k_q: expected a real number|joint_stiffness.*text"),
    ("grasp synergies shape", lambda: _precision(synergies=np.ones((3, 2))), F.ParameterError, "synergy matrix S"),
    ("grasp synergy stiffness", lambda: _precision(synergies=np.ones((4, 2)), k_sigma=np.inf), F.ParameterError,
     "^k_sigma: expected a finite|synergy_stiffness"),
    ("grasp preload length", lambda: _precision(preload=((1.0, 1.0, 1.0), (1.0, 1.0))).parameters(),
     F.ParameterError, "^preload"),
    ("grasp frame", lambda: F.Grasp([F.Chain("a", [F.revolute((0, 0))])], [F.GraspContact(
        "a", 0, (1, 0, 0), np.ones((3, 3)))]).parameters(), F.ParameterError, "contact frame"),
    ("chain q_ref", lambda: F.Chain("a", [F.revolute((0, 0))], q_ref=(np.nan,)), F.ParameterError, "chain a: q_ref"),
    ("chain names", lambda: F.Grasp([F.Chain("a", []), F.Chain("a", [])], []), F.ModelError, "chain names repeat"),
    # URDF hands
    ("urdf robot", lambda: F.UrdfHand(robot="shadow_hand"), F.ModelError, "unknown robot 'shadow_hand'"),
    ("urdf xml", lambda: F.UrdfHand(xml="<robot name='x'><link name='a'/><bad/>"), F.ModelError, "does not load"),
    ("urdf file", lambda: F.UrdfHand(urdf="/nonexistent.urdf"), F.ModelError, "does not load"),
    ("urdf q_ref", lambda: F.UrdfHand(robot="allegro_right_hand", q_ref=np.zeros(3)), F.ParameterError, "q_ref"),
    ("urdf frame", lambda: F.Grasp(None, [F.GraspContact("link_99_tip")], hand=F.UrdfHand(robot="allegro_right_hand")),
     F.ModelError, "no frame 'link_99_tip'"),
    # humanoids
    ("humanoid robot", lambda: F.Humanoid("atlas"), F.ModelError, "unknown humanoid 'atlas'"),
    ("humanoid urdf", lambda: F.Humanoid(urdf="/nonexistent.urdf"), F.ModelError, "does not load"),
    ("posture name", lambda: F.Humanoid("talos", posture="crouch"), F.ParameterError, "posture 'crouch'"),
    ("posture length", lambda: F.Humanoid("talos", posture=np.zeros(5)), F.ParameterError, "posture: expected"),
    ("posture NaN", lambda: F.Humanoid("talos", posture=np.full(32, np.nan)), F.ParameterError, "posture: non-finite"),
    ("posture quaternion", lambda: F.Humanoid("talos", posture=np.zeros(39)), F.ParameterError, "quaternion"),
    ("contact kind", lambda: _talos().stance([HC(FRAME, "magnet")]), F.ModelError, "kind must be one of"),
    ("contact frictionless", lambda: _talos().stance([HC(FRAME, "frictionless")]), F.ModelError, "kind must be"),
    ("contact frame", lambda: _talos().stance([HC("left_toe_link")]), F.ModelError, "no frame 'left_toe_link'"),
    ("contact frame type", lambda: _talos().stance([HC(3)]), F.ParameterError, "frame and name must be text"),
    ("contact normal zero", lambda: _talos().stance([HC(FRAME, normal=(0, 0, 0))]), F.ParameterError, "normal"),
    ("contact normal NaN", lambda: _talos().stance([HC(FRAME, normal=(0, 0, np.nan))]), F.ParameterError, "normal"),
    ("contact normal text", lambda: _talos().stance([HC(FRAME, normal=("0", "0", "1"))]), F.ParameterError, "normal"),
    ("contact offset NaN", lambda: _talos().stance([HC(FRAME, offset=(np.nan, 0, 0))]), F.ParameterError, "offset"),
    ("contact offset short", lambda: _talos().stance([HC(FRAME, offset=(0, 0))]), F.ParameterError, "offset"),
    ("contact mu zero", lambda: _talos().stance([HC(FRAME, mu=0.0)]), F.ParameterError, "mu must be positive"),
    ("contact mu NaN", lambda: _talos().stance([HC(FRAME, mu=np.nan)]), F.ParameterError, "mu must be finite"),
    ("contact mu text", lambda: _talos().stance([HC(FRAME, mu="0.5")]), F.ParameterError, "mu must be a real"),
    ("contact mu bool", lambda: _talos().stance([HC(FRAME, mu=True)]), F.ParameterError, "mu must be a real"),
    ("contact stiffness", lambda: _talos().stance([HC(FRAME, stiffness=-1.0)]), F.ParameterError, "stiffness"),
    ("contact stiffness inf", lambda: _talos().stance([HC(FRAME, stiffness=np.inf)]), F.ParameterError, "stiffness"),
    ("contact f_min", lambda: _talos().stance([HC(FRAME, f_min=-1.0)]), F.ParameterError, "f_min"),
    ("contact f_max", lambda: _talos().stance([HC(FRAME, f_min=5.0, f_max=1.0)]), F.ParameterError, "f_max"),
    ("contact f_max NaN", lambda: _talos().stance([HC(FRAME, f_max=np.nan)]), F.ParameterError, "f_max"),
    ("contact torsion", lambda: _talos().stance([HC(FRAME, "soft_finger")]), F.ParameterError, "torsion"),
    ("contact torsion negative", lambda: _talos().stance([HC(FRAME, "soft_finger", torsion=-1.0)]), F.ParameterError,
     "torsion"),
    ("contact half size", lambda: _talos().stance([HC(FRAME, "surface", half_size=(0.1,))]), F.ParameterError,
     "half_size"),
    ("contacts empty", lambda: _talos().stance([]), F.ModelError, "at least one contact"),
    ("contacts twice", lambda: _talos().stance([HC(FRAME), HC(FRAME)]), F.ModelError, "appear twice"),
    ("contact set name", lambda: _talos().contact_set(["feet", "elbows"]), F.ModelError, "unknown.*elbows"),
    ("feet model", lambda: _talos().feet("toes"), F.ModelError, "feet model"),
    ("stance w_e0", lambda: _talos().stance(_talos().feet(), w_e0=np.zeros(5)), F.ParameterError, "w_e0"),
    ("stance w_e0 NaN", lambda: _talos().stance(_talos().feet(), w_e0=np.full(6, np.nan)), F.ParameterError, "w_e0"),
    ("stance f0", lambda: _talos().stance(_talos().feet(), f0=np.zeros(3)), F.ParameterError, "f0"),
    ("stance joint stiffness", lambda: _talos().stance(_talos().feet(), joint_stiffness=-1.0), F.ParameterError,
     "joint_stiffness"),
    ("stance joint stiffness NaN", lambda: _talos().stance(_talos().feet(), joint_stiffness=np.nan), F.ParameterError,
     "joint_stiffness"),
    ("stance joint stiffness asym", lambda: _talos().stance(_talos().feet(), joint_stiffness=asym(32)),
     F.ParameterError, "joint_stiffness.*symmetric"),
    ("stance infeasible", lambda: _talos().stance([HC("gripper_left_base_link")]), F.ModelError,
     "no contact forces balance"),
    # force optimization
    ("force objective", lambda: _opt(objective="volume"), F.ParameterError, "objective must be one of"),
    ("force cone", lambda: _opt(cone="round"), F.ParameterError, "cone must be one of"),
    ("force solver", lambda: _opt(solver="gurobi"), F.ParameterError, "unknown solver 'gurobi'"),
    ("force solver cone", lambda: _opt(solver="highs"), F.ParameterError, "exact cones need a conic solver"),
    ("force daqp lp", lambda: _opt(cone="inner", solver="daqp"), F.ParameterError, "daqp needs a positive definite"),
    ("force facets 2", lambda: _opt(cone="inner", facets=2), F.ParameterError, "facets must be an integer from 3"),
    ("force facets 65", lambda: _opt(cone="inner", facets=65), F.ParameterError, "facets must be an integer from 3"),
    ("force facets float", lambda: _opt(cone="inner", facets=4.5), F.ParameterError, "facets"),
    ("force facets bool", lambda: _opt(cone="inner", facets=True), F.ParameterError, "facets"),
    ("force linear shape", lambda: _opt(linear=np.ones(2)), F.ParameterError, "linear objective"),
    ("force linear NaN", lambda: _opt(linear=np.full(24, np.nan)), F.ParameterError, "linear objective"),
    ("force load NaN", lambda: forces.optimize(forces.rigid_set(_stance_feet(), np.full(6, np.nan)),
                                               _stance_feet().contacts), F.ParameterError, "non-finite"),
    ("force load shape", lambda: forces.optimize(forces.rigid_set(_stance_feet(), np.zeros(5)),
                                                 _stance_feet().contacts), F.ParameterError, "shape"),
    ("force contacts count", lambda: forces.optimize(_fs()[1], _stance_feet().contacts[:3]), F.ModelError,
     "force components"),
]


@pytest.mark.parametrize("label, call, error, message", ROWS, ids=[r[0] for r in ROWS])
def test_bad_input_is_refused_by_name(label, call, error, message):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(error) as e:
            call()
    assert isinstance(e.value, F.FundamentalError)
    assert re.search(message, str(e.value)), str(e.value)


# -- the command line: exit 2, one line, the flag named ------------------------------------------
CLI = [
    ("derive --levels", ["derive", "grasp", "--levels", "magic"], "magic"),
    ("derive --inputs", ["derive", "grasp", "--inputs", "w_e"], "inputs"),
    ("derive --joints on grasp", ["derive", "grasp", "--joints", "rigid"], "--joints"),
    ("derive --planar on humanoid", ["derive", "humanoid", "--planar"], "--planar"),
    ("derive --latex missing folder", ["derive", "grasp", "--latex", "/nonexistent/f.tex"], "--latex"),
    ("derive --latex folder", ["derive", "grasp", "--latex", "/tmp"], "--latex"),
    ("derive --markdown missing folder", ["derive", "grasp", "--markdown", "/nonexistent/f.md"], "--markdown"),
    ("derive --seed", ["derive", "grasp", "--seed", "-4"], "--seed"),
    ("derive --seed text", ["derive", "grasp", "--seed", "x"], "--seed"),
    ("derive --check", ["derive", "grasp", "--check", "0"], "--check"),
    ("derive --tol", ["derive", "grasp", "--tol", "2"], "--tol"),
    ("derive --sizes", ["derive", "grasp", "--check", "1", "--sizes", "n_c=x"], "--sizes"),
    ("compare --random", ["compare", "grasp", "--random", "-1"], "--random"),
    ("compare --sizes twice", ["compare", "grasp", "--sizes", "n_c=9,n_c=8"], "--sizes"),
    ("compare --sizes unknown", ["compare", "grasp", "--sizes", "n_z=9"], "n_z"),
    ("compare --backend", ["compare", "grasp", "--backend", "gpu"], "--backend"),
    ("codegen --outputs empty", ["codegen", "grasp", "--sizes", "n_c=6,n_q=4,n_s=2", "--outputs", "", "--out", "/tmp/x"],
     "--outputs"),
    ("codegen --sizes", ["codegen", "grasp", "--sizes", "n_c=0", "--out", "/tmp/x"], "--sizes"),
    ("codegen --structure", ["codegen", "grasp", "--sizes", "n_c=6,n_q=4,n_s=2", "--structure", "K_c", "--out", "/tmp/x"],
     "--structure"),
    ("codegen --name", ["codegen", "grasp", "--sizes", "n_c=6,n_q=4,n_s=2", "--name", "a-b", "--out", "/tmp/x"], "name"),
    ("codegen --out foreign", ["codegen", "grasp", "--sizes", "n_c=6,n_q=4,n_s=2", "--out", "/etc"], "/etc"),
    ("codegen --shape", ["codegen", "grasp", "--sizes", "n_c=6", "--shape", "xl", "--out", "/tmp/x"], "--shape"),
    ("example unknown", ["example", "round-grasp"], "round-grasp"),
    ("example --out file", ["example", "precision-grasp", "--out", "/etc/hostname"], "--out"),
    ("example --out not empty", ["example", "precision-grasp", "--out", "/etc"], "--out"),
    ("tasks --rtol", ["tasks", "precision-grasp", "--rtol", "0"], "--rtol"),
    ("taxonomy --plot stdout", ["taxonomy", "precision-grasp", "--plot", "-"], "--plot"),
    ("design --plot folder", ["design", "--plot", "/nonexistent/x.png"], "--plot"),
    ("humanoid --mu huge", ["humanoid", "push", "--mu", "1e308"], "--mu"),
    ("humanoid --mu text", ["humanoid", "push", "--mu", "slippery"], "--mu"),
    ("humanoid --mu negative", ["humanoid", "slope", "--mu", "-0.5"], "--mu"),
    ("humanoid --facets", ["humanoid", "push", "--facets", "2"], "--facets"),
    ("humanoid --contacts", ["humanoid", "stance", "--contacts", "elbows"], "elbows"),
    ("humanoid --posture", ["humanoid", "stance", "--posture", "crouch"], "crouch"),
    ("humanoid --robot", ["humanoid", "stance", "--robot", "atlas"], "--robot"),
    ("humanoid --out file", ["humanoid", "push", "--out", "/etc/hostname"], "--out"),
    ("no command", [], "command"),
]


@pytest.mark.parametrize("label, argv, flag", CLI, ids=[r[0] for r in CLI])
def test_bad_command_lines_exit_2_with_one_line(label, argv, flag, capsys):
    with pytest.raises(SystemExit) as e:
        raise SystemExit(main(argv))
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert flag in err, err


def test_the_table_is_large():
    assert len(PARAM_ROWS) + len(SPD_ROWS) + len(ROWS) + len(CLI) >= 150


# -- a second hostile campaign's findings: accepted where they should have been refused ------------
def _two_fingers_closed():
    from fundamental.robots.closing import close
    from fundamental.robots.hands import Chain, ChainSet, revolute
    from fundamental.robots.objects import Sphere

    hand = ChainSet([Chain(n, [revolute((x, 0.0))], points=((x, 0.0, 0.0), (x, 2.0, 0.0)))
                     for n, x in (("left", -1.0), ("right", 1.0))], planar=True)
    return close(hand, Sphere(pose=[0.0, 1.0, 0.0], radius=0.5), [-1.0, 1.0])


@pytest.mark.parametrize("call, message", [
    # a planar cone about a normal out of the plane lost its friction (two equal edges)
    (lambda: F.analysis.quality.cone_edges([0.0, 0.0, 1.0], 0.5, 8, planar=True), r"^normal: a planar contact"),
    (lambda: F.printing.documents.document(F.canonical_form(F.models.grasp("rigid")), "html"), r"^fmt: "),
    (lambda: F.printing.documents.tex_text(5), r"^text: expected text"),
    (lambda: F.printing.documents.wrap("a b c d", 0, ""), r"^limit: "),
    (lambda: F.printing.documents.wrap("a b c d", -5, ""), r"^limit: "),
    (lambda: F.analysis.synergies.same_span(np.zeros((0, 2)), np.zeros((0, 2))), r"^A, B: matrices with rows"),
    (lambda: _two_fingers_closed().grasp(k_sigma=0.0), r"^k_sigma: a stiffness must be positive definite"),
])
def test_second_campaign_inputs_are_refused_by_name(call, message):
    with pytest.raises(F.ParameterError, match=message):
        call()


@pytest.mark.parametrize("argv, message", [
    (["codegen", "grasp", "--sizes", "n_c=6,n_q=5,n_s=2", "--contacts", "a,b", "--out", "gen"], "--contacts: "),
    (["manifold", "precision-grasp", "regulation", "--directions", "1,0,0", "--values", "-1"],
     "regulation target: compliances along directions"),
    (["manifold", "precision-grasp", "regulation", "--eigenvalues", "-1"], "regulation target: compliances"),
])
def test_second_campaign_flags_are_refused_by_name(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "gen").exists()


# -- a third campaign's findings: a figure's format is checked before the work -------------------
def _not_called(*args, **kwargs):
    raise AssertionError("the work ran before the figure's format was checked")


@pytest.mark.parametrize("argv, where", [
    (["design", "--plot", "out.txt"], "fundamental.studies.designs.compare_designs"),
    (["taxonomy", "precision-grasp", "--plot", "out.docx"], "fundamental.analysis.taxonomy.taxonomy"),
])
def test_a_plot_matplotlib_cannot_write_is_refused_before_the_work(argv, where, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(where, _not_called)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: --plot {argv[-1]}: matplotlib cannot write") and len(err.splitlines()) == 1, err
    assert ".png" in err and "Traceback" not in err
    assert not list(tmp_path.iterdir())


def test_figures_refuse_a_format_before_drawing(tmp_path, monkeypatch):
    from fundamental import figures
    from fundamental.studies import designs

    fig = figures.pyplot().figure()
    with pytest.raises(F.ParameterError, match=r"^path .*x\.txt: matplotlib cannot write a figure in the format 'txt'"):
        figures.save(fig, tmp_path / "x.txt")
    assert not figures.pyplot().fignum_exists(fig.number)  # freed all the same
    monkeypatch.setattr(figures, "pyplot", _not_called)
    tax = F.analysis.taxonomy.Taxonomy({"object": ["w_e", "u"]}, {"object": [{"w_e": False, "u": True}]})
    with pytest.raises(F.ParameterError, match=r"^path .*: matplotlib cannot write .* 'docx'"):
        figures.labyrinth(tax, tmp_path / "x.docx")
    monkeypatch.setattr(designs, "designs", _not_called)
    with pytest.raises(F.ParameterError, match=r"^plot_path .*: matplotlib cannot write .* 'txt'"):
        designs.compare_designs(tmp_path / "y.txt")
    assert not list(tmp_path.iterdir())


def test_a_figure_suffix_is_read_in_any_case(tmp_path):
    from fundamental import figures

    figures.save(figures.pyplot().figure(), tmp_path / "x.PDF")
    figures.save(figures.pyplot().figure(), tmp_path / "plain")
    assert (tmp_path / "x.PDF").read_bytes()[:4] == b"%PDF"
    assert (tmp_path / "plain").read_bytes()[:4] == b"\x89PNG"
