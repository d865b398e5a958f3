"""Sample hands (studies.sample_hands): the paradigmatic human hand with Santello's synergies and
the three-fingered gripper, against the DH products and the grasp's own invariants; the
synergy data read from the packaged file or a user's, bad files refused."""

import json

import numpy as np
import pytest

import fundamental as F
from fundamental.errors import ParameterError
from fundamental.robots.dh import forward, rot_z, trans
from fundamental.studies import sample_hands as SH


def test_the_packaged_synergies_are_santellos_twenty_joints():
    S, qm = SH.load_synergies()
    assert S.shape == (20, 15) and qm.shape == (20,)
    assert np.all(np.abs(qm) < np.pi)  # joint angles in radians


def test_a_users_file_in_the_same_format(tmp_path):
    S, qm = SH.load_synergies()
    path = tmp_path / "mine.json"
    path.write_text(json.dumps({"S": (2 * S[:, :3]).tolist(), "qm": qm.tolist()}))
    g = F.examples.load("paradigmatic-hand", synergies=3, synergies_file=path)
    assert np.allclose(g.synergies, 2 * S[:, :3])
    with pytest.raises(ParameterError, match="^synergies: expected an integer from 0 to 3, got 4"):
        F.examples.load("paradigmatic-hand", synergies=4, synergies_file=path)
    path.write_text(json.dumps({"S": S[:10].tolist(), "qm": qm.tolist()}))
    with pytest.raises(ParameterError, match=r"^synergies_file .*: S: expected shape \(20, any\), got \(10, 15\)"):
        SH.load_synergies(path)
    path.write_text("not json")
    with pytest.raises(ParameterError, match="^synergies_file .*: cannot be read as JSON"):
        SH.load_synergies(path)


def _entries(S, value):
    rows = S.tolist()
    rows[3][1] = value
    return rows


@pytest.mark.parametrize("field, value", [
    ("S", True), ("S", "0.5"), ("S", None), ("S", [0.5]), ("S", float("nan")), ("S", float("inf")),
    ("qm", True), ("qm", "0.5"), ("qm", None), ("qm", float("nan")),
])
def test_a_synergies_file_with_booleans_text_or_nulls_is_refused(tmp_path, field, value):
    """JSON true, a string, null, a nested list, NaN or Infinity among the numbers is refused,
    naming the file and the field, not converted to a number (true would have been 1.0)."""
    S, qm = SH.load_synergies()
    data = {"S": S.tolist(), "qm": qm.tolist()}
    if field == "S":
        data["S"] = _entries(S, value)
    else:
        data["qm"] = qm.tolist()[:5] + [value] + qm.tolist()[6:]
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ParameterError, match=rf"^synergies_file .*bad.json: {field}\b"):
        SH.load_synergies(path)


@pytest.mark.parametrize("field, value, pattern", [
    ("S", 1e200, r"S: value 1e\+200 at index \(3, 1\) is beyond 1e\+100"),
    ("qm", 1e200, r"qm\[5\] \(rad\): expected a number in \[-6.28319, 6.28319\], got 1e\+200"),
    ("qm", 1e30, r"qm\[5\] \(rad\)"),  # the fingertips' kinematics gave NaN ("n: non-finite value nan")
    ("qm", 45.0, r"qm\[5\] \(rad\)"),  # a mean posture in degrees
])
def test_a_synergies_file_past_its_bounds_is_refused_naming_the_file_and_field(tmp_path, field, value, pattern):
    """S past the 1e100 cap was accepted; qm = 1e200 rad was refused by the fingertips'
    kinematics, naming neither the file nor the field."""
    S, qm = SH.load_synergies()
    data = {"S": _entries(S, value) if field == "S" else S.tolist(),
            "qm": qm.tolist()[:5] + [value] + qm.tolist()[6:] if field == "qm" else qm.tolist()}
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ParameterError, match=r"^synergies_file .*bad.json: " + pattern):
        F.examples.load("paradigmatic-hand", synergies_file=path)


@pytest.mark.parametrize("data, pattern", [
    ([1, 2], "expected an object"), ({"qm": [0.0] * 20}, r"S: expected real numbers, got None"),
    ({"S": [[0.0]] * 20}, r"qm: expected real numbers, got None"),
    ({"S": [[]] * 20, "qm": [0.0] * 20}, r"S, its number of synergies"),
    ({"S": [[0.0] * 21] * 20, "qm": [0.0] * 20}, r"S, its number of synergies: expected an integer from 1 to 20"),
    ({"S": [[0.0]] * 20, "qm": [0.0] * 19}, r"qm: expected shape \(20,\) or \(20, 1\)"),
])
def test_a_synergies_file_without_its_fields_is_refused(tmp_path, data, pattern):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ParameterError, match="^synergies_file .*: " + pattern):
        SH.load_synergies(path)


@pytest.mark.parametrize("value", [True, 3, "", "\0", [], "/nonexistent/synergies.json"])
def test_a_synergies_path_that_is_not_a_file_is_refused(tmp_path, value):
    with pytest.raises(ParameterError, match="^synergies_file"):
        SH.load_synergies(value)
    with pytest.raises(ParameterError, match="^synergies_file .*is a folder"):
        SH.load_synergies(tmp_path)


HOSTILE = [float("nan"), float("inf"), True, 1 + 2j, "3", None, [], -1, 10**12]
LENGTHS = [v for v in HOSTILE if v != 10**12] + [0.0, 1e308]  # 1e12 is a length (in um, say)


@pytest.mark.parametrize("name, values", [
    ("synergies", HOSTILE + [2.0, 16]),
    ("k_c", [float("nan"), True, 1 + 2j, "3", None, -1.0, 0.0]),
    ("k_q", [float("nan"), True, "3", -1.0, np.ones(3)]),
    ("k_sigma", [float("nan"), True, "3", -1.0, -np.eye(2)]),
    ("squeeze", [float("nan"), float("inf"), True, 1 + 2j, "3", None, 1e308]),
])
def test_the_paradigmatic_sphere_refuses_hostile_arguments_by_name(name, values):
    for value in values:
        args = {"synergies": 2, name: value}
        with pytest.raises(ParameterError, match=rf"^{name}\b"):
            SH.paradigmatic_sphere(**args)


@pytest.mark.parametrize("call, name, values", [
    (lambda v: SH.modular_chains(fingers=v), "fingers", HOSTILE + [0, 2.0, 101]),
    (lambda v: SH.modular_chains(modules=v), "modules", HOSTILE + [0, 2.0, 101]),
    (lambda v: SH.modular_chains(length=v), "length", LENGTHS),
    (lambda v: SH.modular_chains(spacing=v), "spacing", LENGTHS),
    (lambda v: SH.modular_chains(q_ref=v), "q_ref", [v for v in HOSTILE if v is not None] + [np.zeros(8)]),
    (lambda v: SH.three_fingered_chains(radius=v), "radius", LENGTHS),
    (lambda v: SH.three_fingered_chains(length=v), "length", LENGTHS),
    (lambda v: SH.three_fingered_chains(q_ref=v), "q_ref", [True, "3", np.zeros(7), [True] * 8]),
    (lambda v: SH.paradigmatic_chains(q_ref=v), "q_ref", [True, "3", np.zeros(19), [np.nan] * 20]),
    (lambda v: SH.fingertip_sphere_grasp(v, "g"), "chains", [None, [], "chains", [1, 2]]),
    (lambda v: SH.fingertip_sphere_grasp(SH.three_fingered_chains(), v), "name", [None, "", 3]),
])
def test_sample_hands_refuse_hostile_arguments_by_name(call, name, values):
    for value in values:
        with pytest.raises(ParameterError, match=rf"^{name}\b"):
            call(value)


def test_the_paradigmatic_fingertips_are_the_dh_fingertips():
    S, qm = SH.load_synergies()
    chains = SH.paradigmatic_chains(qm)
    assert [c.name for c in chains] == list(SH.FINGERS) and sum(len(c.joints) for c in chains) == 20
    index = [[-np.pi / 2, 0, 0, 0], [0, 0.037, 0, 0], [0, 0.030, 0, 0], [0, 0.015, 0, 0]]
    want = forward(index, trans(-0.024, 0.073) @ rot_z(np.pi / 2), qm[4:8])[:3, 3]
    assert np.allclose(SH._tip(chains[1]), want, atol=1e-12)


def test_the_paradigmatic_grasp():
    g = F.examples.load("paradigmatic-hand")
    assert g.n_q == 20 and g.n_c == 15 and g.synergies.shape == (20, 2)
    G = g.grasp_matrix()
    assert np.abs(G @ g.preload_forces()).max() < 1e-12  # the preload is internal
    centre, r = np.asarray(g.object_position), g.object_shape[1]
    for ct, n in zip(g.contacts, g.inward_normals(), strict=True):  # the normals point at the centre
        R = np.asarray(ct.frame)
        assert np.allclose(R @ n, (centre - ct.position) / np.linalg.norm(centre - ct.position))
    nf = F.canonical_form(g.system()).evaluate(g.parameters())
    assert np.abs(G @ nf.named("controllable_internal_forces")).max() < 1e-9  # G R_f = 0
    assert np.allclose(G @ nf.named("force_transmission"), -np.eye(6), atol=1e-9)  # G T_f = -I
    assert 0 < r < 0.06


def test_the_three_fingered_gripper():
    chains = SH.three_fingered_chains()
    assert [len(c.joints) for c in chains] == [2, 3, 3]
    tips = np.array([c.points[-1] for c in chains])
    assert np.allclose(tips[:, 2], 0.1) and np.allclose(np.linalg.norm(tips[:, :2], axis=1), 0.05)
    g = SH.fingertip_sphere_grasp(SH.three_fingered_chains(np.array([0.6, 0.5, 0.0, 0.6, 0.5, 0.0, 0.6, 0.5])),
                                  "three-fingered")
    assert g.n_q == 8 and np.abs(g.grasp_matrix() @ g.preload_forces()).max() < 1e-12


def test_the_three_fingered_gripper_flexes_inward_and_spreads_about_the_palm_normal():
    """The docstring's layout, from plane geometry: finger k's base at radius r and angle a_k; its
    first flexion by q (the rest straight) turns the straight finger (2 links of L) in the plane of
    the base's radius and the vertical, the tip at base + 2L (sin q inward + cos q up); the second
    flexion bends the last link alone; the spread by s turns the straight finger about the
    vertical through its base, which leaves the tip where it is, and the flexed tip sideways."""
    r, L, q = 0.05, 0.05, 0.4
    up = np.array([0.0, 0.0, 1.0])
    for k, a in enumerate((0.0, 2 * np.pi / 3, -2 * np.pi / 3)):
        radial = np.array([np.cos(a), np.sin(a), 0.0])
        base = r * radial
        flex = [0, 3, 6][k]  # finger k's first flexion joint in q_ref (fingers 2, 3: after the spread)
        for j, want in ((flex, base + 2 * L * (-np.sin(q) * radial + np.cos(q) * up)),
                        (flex + 1, base + L * up + L * (-np.sin(q) * radial + np.cos(q) * up))):
            q_ref = np.zeros(8)
            q_ref[j] = q
            assert np.allclose(SH._tip(SH.three_fingered_chains(q_ref)[k]), want, atol=1e-12)
        if k:  # the spread, then the flexion: the bent tip turned by s about the base's vertical
            s = 0.3
            q_ref = np.zeros(8)
            q_ref[flex - 1], q_ref[flex] = s, q
            c, sn = np.cos(s), np.sin(s)
            inward = -radial
            turned = c * inward + sn * np.cross(up, inward)  # inward turned by s about +z
            want = base + 2 * L * (np.sin(q) * turned + np.cos(q) * up)
            assert np.allclose(SH._tip(SH.three_fingered_chains(q_ref)[k]), want, atol=1e-12)


def test_the_hand_figure_draws_fingers_object_and_forces(tmp_path):
    from fundamental.robots.objects import Box

    g = F.examples.load("paradigmatic-hand")
    for obj in (None, Box(pose=np.asarray(g.object_position), size=(0.03, 0.03, 0.05))):
        out = tmp_path / f"hand-{obj is None}.png"
        F.figures.hand_figure(g, out, obj=obj)
        assert out.stat().st_size > 10_000
    with pytest.raises(F.FundamentalError, match="symbolic link"):
        (tmp_path / "link.png").symlink_to(tmp_path / "elsewhere.png")
        F.figures.hand_figure(g, tmp_path / "link.png")


def test_the_modular_hand_and_the_underactuated_sample():
    chains = SH.modular_chains(fingers=3, modules=4, length=0.02)
    assert [len(c.joints) for c in chains] == [4, 4, 4]
    for c in chains:  # identical modules: equal links, straight up at q = 0
        p = np.array(c.points)
        assert np.allclose(np.linalg.norm(np.diff(p, axis=0), axis=1), 0.02) and np.allclose(p[:, :2], p[0, :2])
    flexed = SH.modular_chains(fingers=1, modules=2, length=1.0, q_ref=[np.pi / 2, 0.0])
    assert np.allclose(SH._tip(flexed[0]), [0.0, 2.0, 0.0], atol=1e-12)  # curls towards +y
    adaptive, _, _ = F.examples.softhand_like()
    assert adaptive.levels == ["adaptive_synergy"]
    with pytest.raises(ParameterError, match="^fingers: expected an integer from 1"):
        SH.modular_chains(fingers=0)
