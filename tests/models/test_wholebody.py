"""The one whole-body builder (docs/theory/flme.md): new topologies against the dense solve, closed
forms and equilibrium invariants; grasp and humanoid as presets; bad descriptions."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from oracles import assert_blocks_close, tolerance

import fundamental as F
from fundamental.cli import main
from fundamental.models import Body, Chains, Contacts, wholebody

_cache = {}


def box_cf(joints, geometric, com):
    key = (joints, geometric, com)
    if key not in _cache:
        sys = F.models.humanoid_with_box(joints, geometric, com)
        # the form users get; with elastic joints and geometric terms choosing it takes ~17 s
        # (every pivot order is tried), so that one case takes the displacement method alone
        slow = joints == "elastic" and geometric
        _cache[key] = (sys, F.canonical_form(sys, policies=["displacement_method"] if slow else None))
    return _cache[key]


@pytest.mark.parametrize("joints, geometric, com", [("rigid", False, True), ("elastic", False, False),
                                                    ("rigid", True, True), ("elastic", True, True)])
@given(seed=st.integers(0, 10_000), n_f=st.integers(8, 14), n_h=st.integers(7, 10), n_q=st.integers(6, 12))
def test_humanoid_with_box_against_dense(joints, geometric, com, seed, n_f, n_h, n_q):
    """More contact components than wrench components on each body: with exactly six, a random
    G_bf or G_o is square and its conditioning, not the algebra, decides the error."""
    sys, cf = box_cf(joints, geometric, com)
    p = F.random_params(sys, {"n_f": n_f, "n_h": n_h, "n_q": n_q}, np.random.default_rng(seed))
    num, ref = cf.evaluate(p), F.numeric_canonical_form(sys, p)
    # The closed form satisfies the FWBE (a wrong formula leaves a backward error of order 1;
    # round-off through three chained pivot inverses leaves ~1e-11 on these random instances) ...
    assert backward_error(sys, p, num) < 1e-9
    # ... and matches the dense solve within a hundred times the grasp tests' allowance: it
    # chains three composite pivots (C_u, C_u_o, C_q), each inverted on its own, and the
    # hands' forces come out as a small difference of large terms
    assert_blocks_close([(pq, num.map(*pq), ref.map(*pq)) for pq in ref.pairs()], 100 * tolerance(sys, p))


def backward_error(sys, p, num):
    """||Phi_D M + Phi_I|| / (||Phi_D|| ||M|| + ||Phi_I||): how far the maps are from solving Phi x = 0."""
    from fundamental.core import dense
    from fundamental.core.algebra import BlockEvaluator as Evaluator
    from fundamental.core.params import bind
    sizes, arrays = bind(sys, p)
    phi = dense.dense(sys, Evaluator(arrays, sizes))
    cols = dense.column_slices(sys, sizes)
    deps = [v.name for v in sys.variables if v.name not in num.inputs]
    phi_d = np.hstack([phi[:, cols[n]] for n in deps])
    phi_i = np.hstack([phi[:, cols[n]] for n in num.inputs])
    M = np.vstack([np.hstack([num.map(o, i) for i in num.inputs]) for o in deps])
    return np.linalg.norm(phi_d @ M + phi_i) / (np.linalg.norm(phi_d) * np.linalg.norm(M) + np.linalg.norm(phi_i))


def test_humanoid_with_box_equilibria():
    """Without geometric terms a joint motion changes neither the box's nor the base's load."""
    sys, cf = box_cf("elastic", False, False)
    p = F.random_params(sys, {"n_f": 12, "n_h": 9, "n_q": 10}, np.random.default_rng(5))
    num = cf.evaluate(p)
    R_ff, R_fh = num.named("controllable_foot_forces"), num.named("controllable_hand_forces")
    scale = np.abs(R_fh).max()
    assert np.abs(p["G_o"] @ R_fh).max() < 1e-10 * scale
    assert np.abs(p["G_bf"] @ R_ff + p["G_bh"] @ R_fh).max() < 1e-10 * scale
    # a wrench on the box is carried by the hands (G_o f_hands = -w_o) and passes through the
    # robot to the feet without loading the base (G_bf f_feet + G_bh f_hands = 0)
    F_f, F_h = num.map("f_feet", "w_o"), num.map("f_hands", "w_o")
    assert np.allclose(p["G_o"] @ F_h, -np.eye(6))
    assert np.abs(p["G_bf"] @ F_f + p["G_bh"] @ F_h).max() < 1e-10 * np.abs(F_h).max()


def test_two_hands_on_one_object_is_the_stacked_grasp():
    """Two chain sets, two contact sets: C_g = (G K G^T)^-1 with G = [G_l G_r], K = diag(K_l, K_r)."""
    sys = wholebody([Body("palm", floating=False), Body("object")],
                    [Chains("left", "palm", n_q="n_1"), Chains("right", "palm", n_q="n_2")],
                    [Contacts("l", "left", "object", "n_a"), Contacts("r", "right", "object", "n_b")],
                    geometric=False, body_geometric=False)
    cf = F.canonical_form(sys)
    p = F.random_params(sys, {"n_1": 4, "n_2": 5, "n_a": 6, "n_b": 3}, np.random.default_rng(2))
    num = cf.evaluate(p)
    G = np.hstack([p["G_object_l"], p["G_object_r"]])
    K = np.block([[p["K_l"], np.zeros((6, 3))], [np.zeros((3, 6)), p["K_r"]]])
    C_g = np.linalg.inv(G @ K @ G.T)
    assert np.allclose(num.named("compliance_object"), C_g, rtol=1e-9)
    # each hand's joints move the object through its own contacts: R_u = C_g G K J S
    J = np.block([[p["J_l"], np.zeros((6, 5))], [np.zeros((3, 4)), p["J_r"]]])
    R_u = C_g @ G @ K @ J
    got = np.hstack([num.map("u_object", "q_left"), num.map("u_object", "q_right")])
    assert np.allclose(got, R_u, rtol=1e-9)


def test_a_box_resting_on_the_ground():
    """A contact between two bodies (no chain): the box's compliance is (G K G^T)^-1."""
    sys = wholebody([Body("ground", floating=False), Body("box")], [], [Contacts("rest", "box", "ground", "n_c")],
                    body_geometric=False)
    cf = F.canonical_form(sys)
    p = F.random_params(sys, {"n_c": 12}, np.random.default_rng(1))
    C = np.linalg.inv(p["G_box_rest"] @ p["K_rest"] @ p["G_box_rest"].T)
    assert np.allclose(cf.evaluate(p).named("compliance_box"), C, rtol=1e-9)


def test_presets_are_the_builder():
    """grasp and humanoid go through wholebody: same rows, same blocks as docs/theory/fge.md and 4."""
    g = F.models.grasp("rigid", preload=False)
    assert [e.name for e in g.equations] == ["contact", "hand_equilibrium", "object_equilibrium",
                                            "hand_congruence", "object_congruence"]
    assert str(g.blocks["object_equilibrium", "f"]) == "G" and str(g.blocks["contact", "c_o"]) == "K_c"
    h = F.models.humanoid("elastic")
    assert str(h.blocks["base_equilibrium", "f"]) == "G_b" and str(h.blocks["base_equilibrium", "w_e"]) == "-I"
    assert str(h.blocks["robot_congruence", "u"]) == "-G_b.T" and h.default_inputs == ("q_r", "w_e")


def test_bad_whole_body_description():
    palm, obj = Body("palm", floating=False), Body("object")
    with pytest.raises(F.ModelError, match="root 'wrist' is not a body"):
        wholebody([palm, obj], [Chains("hand", "wrist")], [])
    with pytest.raises(F.ModelError, match="side 'finger' is neither a chain set nor a body"):
        wholebody([palm, obj], [Chains("hand", "palm")], [Contacts("c", "finger", "object")])
    with pytest.raises(F.ModelError, match="body 'table' is not a body"):
        wholebody([palm, obj], [Chains("hand", "palm")], [Contacts("c", "hand", "table")])
    with pytest.raises(F.ModelError, match="centre-of-mass row needs a floating root"):
        wholebody([palm, obj], [Chains("hand", "palm", com=True)], [Contacts("c", "hand", "object")])
    with pytest.raises(F.ModelError, match="at least one floating body"):
        wholebody([palm], [Chains("hand", "palm")], [Contacts("c", "hand", "palm")])
    with pytest.raises(F.ModelError, match="distinct names; repeated: \\['hand'\\]"):
        wholebody([palm, obj, Body("hand")], [Chains("hand", "palm")], [])
    with pytest.raises(F.ModelError, match="unknown stack 'soft'"):
        wholebody([palm, obj], [Chains("hand", "palm", levels="soft")], [Contacts("c", "hand", "object")])


def test_humanoid_box_cli(capsys):
    assert main(["derive", "humanoid-box", "--joints", "rigid", "--no-geometric", "--check", "2",
                 "--sizes", "n_f=12,n_h=6,n_q=8"]) == 0
    out = capsys.readouterr().out
    assert "controllable_hand_forces" in out and "PASS" in out


NAMES = [None, 2.5, True, 1 + 2j, [], "", 3]
FLAGS = [None, 2.5, 1, "yes", []]
SIZES = [None, 2.5, True, 1 + 2j, [], "", "12", -1, 0, 10**12]


@pytest.mark.parametrize("make, name, values", [
    (lambda v: Body(v), "name of a body", NAMES), (lambda v: Body("b", floating=v), "floating of body b", FLAGS),
    (lambda v: Body("b", n_w=v), "n_w of body b", SIZES), (lambda v: Chains(v, "palm"), "name of a chain set", NAMES),
    (lambda v: Chains("h", v), "root of chain set h", NAMES),
    (lambda v: Chains("h", "palm", n_q=v), "n_q of chain set h", SIZES),
    (lambda v: Chains("h", "palm", n_s=v), "n_s of chain set h", SIZES),
    (lambda v: Chains("h", "palm", com=v), "com of chain set h", FLAGS),
    (lambda v: Contacts(v, "h", "o"), "name of a contact set", NAMES),
    (lambda v: Contacts("c", v, "o"), "side of contact set c", NAMES),
    (lambda v: Contacts("c", "h", v), "body of contact set c", NAMES),
    (lambda v: Contacts("c", "h", "o", n_c=v), "n_c of contact set c", SIZES),
])
def test_whole_body_parts_refuse_hostile_fields_by_name(make, name, values):
    """Every field of a body, chain set or contact set is checked when it is made; text is a
    name or a symbol name, never a number."""
    for value in values:
        with pytest.raises(F.ModelError, match=rf"^{name}"):
            make(value)


@pytest.mark.parametrize("kw, name", [
    (dict(bodies="palm"), "bodies"), (dict(chains=[("hand", "palm")]), "chains"), (dict(contacts=None), "contacts"),
    (dict(geometric=1), "geometric"), (dict(body_geometric=None), "body_geometric"),
    (dict(commands_first="no"), "commands_first"), (dict(world_load=0), "world_load"),
])
def test_wholebody_refuses_hostile_arguments_by_name(kw, name):
    args = dict(bodies=[Body("palm", floating=False), Body("object")], chains=[Chains("hand", "palm")],
                contacts=[Contacts("c", "hand", "object")]) | kw
    with pytest.raises(F.ModelError, match=rf"^{name}\b"):
        wholebody(**args)
    with pytest.raises(F.ModelError, match=r"^joints\b"):
        F.models.humanoid_with_box(joints="soft")
