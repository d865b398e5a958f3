"""``fundamental grasp-plan``: the ranked table checked against the grasp matrix rebuilt here
from the written contacts (numpy only), the --out contents parsed back and their figures
reviewed, bad input refused with exit 2 and one line, and the mapped synergies checked by
finite differences of the fingertips against the mapping's defining property."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from fundamental import figures
from fundamental.cli import main
from tests.figure_review import review


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _grasp_matrix(contacts) -> np.ndarray:
    """G of hard-finger contacts in the palm frame: [I; [p - o]x] per contact (the contact frames'
    rotations leave its singular values as they are)."""
    blocks = []
    for c in contacts:
        p = np.array([float(c[k]) for k in ("px", "py", "pz")])
        o = np.array([float(c[k]) for k in ("ox", "oy", "oz")])
        d = p - o
        blocks.append(np.vstack([np.eye(3), [[0, -d[2], d[1]], [d[2], 0, -d[0]], [-d[1], d[0], 0]]]))
    return np.hstack(blocks)


def test_the_table_ranks_by_the_index_of_the_written_grasps(tmp_path, capsys, monkeypatch):
    seen = []
    monkeypatch.setattr(figures, "_review", lambda fig, path: seen.append((path, review(fig))))
    out = tmp_path / "plan"
    code = main(["grasp-plan", "allegro", "cylinder", "--samples", "3", "--seed", "2", "--index",
                 "min_singular_value_G", "--out", str(out)])
    printed = capsys.readouterr().out
    assert code == 0
    grasps, contacts = _rows(out / "grasps.csv"), _rows(out / "contacts.csv")
    ranked = [g for g in grasps if g["rank"]]
    assert ranked and [int(g["rank"]) for g in ranked] == list(range(1, len(ranked) + 1))
    values = []
    for g in ranked:
        mine = [c for c in contacts if c["sample"] == g["sample"]]
        assert len(mine) == int(g["contacts"])
        sigma = np.linalg.svd(_grasp_matrix(mine), compute_uv=False).min()
        assert float(g["min_singular_value_G"]) == pytest.approx(sigma, rel=1e-9)
        values.append(sigma)
    assert values == sorted(values, reverse=True)
    # the printed table: the same samples in the same order, rejected ones after
    lines = [line.split() for line in printed.splitlines()[2:] if line.split() and line.split()[0].isdigit()]
    assert [row[1] for row in lines] == [g["sample"] for g in ranked]
    pngs = sorted(out.glob("grasp_*.png"))
    assert len(pngs) == min(3, len(ranked)) and all(p.stat().st_size > 0 for p in pngs)
    assert sorted(str(p) for p, _ in seen) == sorted(str(p) for p in pngs)
    assert all(not problems for _, problems in seen), seen


def _epsilon(contacts, mu=0.5, k=8) -> float:
    """Ferrari and Canny's epsilon rebuilt here from the written contacts: each contact's force
    cone about its inward normal as a k-edge inner pyramid of unit normal force (the first tangent
    n x e_1, or n x e_2 for a normal near e_1), each edge's wrench (f, (p - o) x f) with the moments
    divided by the largest |p - o|, and the distance from 0 to the boundary of their convex hull
    (SciPy's Qhull, directly): the least offset of its facet planes."""
    from scipy.spatial import ConvexHull

    p = np.array([[float(c[a]) for a in ("px", "py", "pz")] for c in contacts])
    o = np.array([[float(c[a]) for a in ("ox", "oy", "oz")] for c in contacts])
    n = np.array([[float(c[a]) for a in ("nx", "ny", "nz")] for c in contacts])
    scale = np.linalg.norm(p - o, axis=1).max()
    wrenches = []
    for pi, oi, ni in zip(p, o, n, strict=True):
        ni = ni / np.linalg.norm(ni)
        t1 = np.cross(ni, [1.0, 0.0, 0.0] if abs(ni[0]) < 0.9 else [0.0, 1.0, 0.0])
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(ni, t1)
        for a in 2 * np.pi * np.arange(k) / k:
            f = ni + mu * (np.cos(a) * t1 + np.sin(a) * t2)
            wrenches.append(np.r_[f, np.cross(pi - oi, f) / scale])
    hull = ConvexHull(np.array(wrenches))
    return float(-hull.equations[:, -1].max()) if np.all(hull.equations[:, -1] < 0) else 0.0


@pytest.mark.parametrize("hand, kind", [("allegro", "box"), ("three-fingered", "sphere"),
                                        ("three-fingered", "cylinder"), ("three-fingered", "box"),
                                        ("modular", "sphere"), ("modular", "cylinder"), ("modular", "box")])
def test_the_default_box_is_grasped(hand, kind, tmp_path, capsys):
    """At its default object size and pose (a box; the three-fingered gripper's and the modular
    hand's sphere and cylinder too; the modular hand's with its palm) and the default samples, the hand ranks a grasp of at least 3 contacts whose
    epsilon, rebuilt here from contacts.csv, is positive and the one written."""
    out = tmp_path / kind
    assert main(["grasp-plan", hand, kind, "--out", str(out)]) == 0
    capsys.readouterr()
    grasps, contacts = _rows(out / "grasps.csv"), _rows(out / "contacts.csv")
    best = [g for g in grasps if g["rank"] == "1"]
    assert best, grasps
    mine = [c for c in contacts if c["sample"] == best[0]["sample"]]
    assert len(mine) == int(best[0]["contacts"]) >= 3
    eps = _epsilon(mine)
    assert eps > 1e-3
    assert float(best[0]["epsilon"]) == pytest.approx(eps, rel=1e-6)


@pytest.mark.parametrize("argv, words", [
    (["allegro", "sphere", "--size", "0"], "--size"),
    (["allegro", "sphere", "--size", "0.01,0.02"], "--size: a sphere takes 1"),
    (["allegro", "box", "--size", "0.1,0.1"], "--size: a box takes 3"),
    (["allegro", "sphere", "--size", "nan"], "--size"),
    (["allegro", "sphere", "--pose", "0.1,0.2"], "--pose"),
    (["allegro", "sphere", "--pose", "0,0,0.1,4,0,0"], "--pose: a rotation vector of at most pi"),
    (["allegro", "sphere", "--samples", "-3"], "--samples"),
    (["allegro", "sphere", "--seed", "-1"], "--seed"),
    (["allegro", "sphere", "--synergies", "3"], "--synergies: the allegro hand has 2"),
    (["allegro", "sphere", "--index", "grip"], "--index"),
    (["allegro", "sphere", "--compare-human"], "--compare-human"),
    (["allegro", "ball"], "object"),
    (["lefty", "sphere"], "hand"),
])
def test_bad_input_exits_2_with_one_line(argv, words, capsys):
    assert main(["grasp-plan", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and words in err[0], err


def test_out_refuses_a_symlink_a_file_and_a_foreign_folder(tmp_path, capsys):
    (tmp_path / "victim").write_text("keep")
    (tmp_path / "link").symlink_to(tmp_path / "victim")
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "mine.txt").write_text("the user's")
    for target in ("link", "victim", "full"):
        assert main(["grasp-plan", "allegro", "sphere", "--samples", "1", "--out", str(tmp_path / target)]) == 2
        assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert (tmp_path / "victim").read_text() == "keep" and sorted(p.name for p in (tmp_path / "full").iterdir()) == [
        "mine.txt"]


def _sphere_model(points) -> np.ndarray:
    """The 3 n x 7 fingertip velocities of a virtual sphere's (v, w, rho), built here."""
    o = points.mean(axis=0)
    r = np.linalg.norm(points - o, axis=1).mean()
    rows = []
    for p in points:
        d = p - o
        rows.append(np.hstack([np.eye(3), -np.array([[0, -d[2], d[1]], [d[2], 0, -d[0]], [-d[1], d[0], 0]]),
                               (d / r)[:, None]]))
    return np.vstack(rows), r


def _fd_jacobian(tips, q, eps=1e-6) -> np.ndarray:
    p0 = tips(q).ravel()
    return np.column_stack([(tips(q + eps * e).ravel() - p0) / eps for e in np.eye(len(q))])


#: the Allegro palm frame's coordinates of the paradigmatic hand's palm axes, read off the two
#: models: human x (index to little) is the Allegro's -y (index at +y, ring at -y), human y (along
#: the fingers) its +z, human z (the back of the hand) its -x (the Allegro's palm faces +x)
HUMAN_TO_ALLEGRO = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def test_the_mapped_synergies_are_the_least_squares_solve_of_finite_differences():
    """The mapping's defining solve redone from forward kinematics alone: fingertip Jacobians by
    finite differences at the human's open posture and the Allegro's pre-grasp, the virtual
    spheres built here, S_r = J_r^+ A_r diag(k R, R, k) A_h^+ J_h S_h. At the pre-grasp J_r has full
    row rank, so the robot's fingertips reach the target exactly (flat, its rank is 5)."""
    from fundamental.robots.kinematics import exp_twist
    from fundamental.studies.grasp_synthesis import mapped_synergies

    human, robot, m = mapped_synergies(2)
    tips = robot.close_options["tips"]

    def human_tips(q):
        out = []
        for c in human.hand.at(q).chains:  # forward kinematics of each chain to its last link point
            g = np.eye(4)
            for joint, qk in zip(c.joints, c.q_ref, strict=True):
                g = g @ exp_twist(joint.screw(False), qk)
            out.append((g @ np.append(c.points[-1], 1.0))[:3])
        return np.array(out)

    def robot_tips(q):
        return np.array([robot.hand.at(q).frame_pose(t)[:3, 3] for t in tips])

    R = HUMAN_TO_ALLEGRO
    flat = robot_tips(np.zeros(robot.hand.n_q))  # index, middle, ring, thumb
    across = flat[2] - flat[0]
    assert R @ [1, 0, 0] == pytest.approx(across / np.linalg.norm(across), abs=1e-3)
    assert np.linalg.matrix_rank(_fd_jacobian(robot_tips, np.zeros(robot.hand.n_q)), tol=1e-4) == 5
    qh, qr = human.hand.q_ref, robot.hand.q_ref
    assert not np.allclose(qr, 0)  # the pre-grasp, not the flat hand
    A_h, r_h = _sphere_model(human_tips(qh))
    A_r, r_r = _sphere_model(robot_tips(qr))
    k = r_r / r_h
    assert k == pytest.approx(m.scale, rel=1e-12)
    J_h, J_r = _fd_jacobian(human_tips, qh), _fd_jacobian(robot_tips, qr)
    assert np.linalg.matrix_rank(J_r, tol=1e-4) == 12
    M = np.zeros((7, 7))
    M[:3, :3], M[3:6, 3:6], M[6, 6] = k * R, R, k
    target = A_r @ M @ np.linalg.pinv(A_h) @ J_h @ human.synergies[:, :2]
    S_r = np.linalg.pinv(J_r, rcond=1e-6) @ target
    assert np.allclose(S_r, m.S_robot, rtol=0, atol=1e-4 * np.abs(m.S_robot).max())
    assert np.linalg.norm(J_r @ S_r - target) < 1e-6 * np.linalg.norm(target)


@pytest.mark.parametrize("kind", ["sphere", "cylinder"])
def test_the_allegro_grasps_what_the_human_grasps(kind):
    """From its pre-grasp, along the mapped synergies, the Allegro touches the scaled object with
    at least 3 fingertips, each contact on the object's surface (the distance from the axis or the
    centre computed here), and the grasp's indices are finite; its G's smallest singular value
    is rebuilt here from the contacts."""
    from fundamental.studies.grasp_synthesis import compare_human

    c = compare_human(kind, progress=False)
    human_obj, robot_obj = c.objects
    assert robot_obj.size == pytest.approx(c.mapping.scale * np.asarray(human_obj.size), rel=1e-12)
    contacts = c.robot.closure.contacts
    assert len(contacts) >= 3 and not c.robot.reason
    o, axis = robot_obj.pose[:3, 3], robot_obj.pose[:3, 2]
    for k in contacts:
        d = np.asarray(k.point) - o
        radial = d - (d @ axis) * axis if kind == "cylinder" else d
        assert np.linalg.norm(radial) == pytest.approx(robot_obj.size[0], abs=2e-4)
    assert all(np.isfinite(v) for v in c.robot_indices.values()), c.robot_indices
    rows = [{"px": p[0], "py": p[1], "pz": p[2], "ox": o[0], "oy": o[1], "oz": o[2]}
            for p in (k.point for k in contacts)]
    sigma = np.linalg.svd(_grasp_matrix(rows), compute_uv=False).min()
    assert c.robot_indices["min_singular_value_G"] == pytest.approx(sigma, rel=1e-6)
    assert c.robot_indices["epsilon"] > 0  # the contacts balance every wrench


@pytest.mark.parametrize("kind", ["sphere", "cylinder", "box"])
def test_the_allegro_closing_stays_within_its_joint_limits(kind):
    """Along the mapped direction a joint at its URDF limit stops (the thumb's joint 15 reaches its
    lower limit): every joint of the returned closing, and of the grasp built on it, lies within
    the limits of a pinocchio model built here from the URDF, matched by joint name."""
    import pinocchio as pin

    from fundamental.robots.urdf import HANDS, example_robot_path
    from fundamental.studies.grasp_synthesis import compare_human

    model = pin.buildModelFromUrdf(str(example_robot_path(HANDS["allegro_right_hand"])))
    limits = {model.names[j]: (model.lowerPositionLimit[model.joints[j].idx_q],
                               model.upperPositionLimit[model.joints[j].idx_q]) for j in range(1, model.njoints)}
    c = compare_human(kind, progress=False)
    hand = c.robot.closure.hand
    for q in (c.robot.closure.q, c.robot.grasp.q_ref):
        for j in range(1, hand.model.njoints):
            name = hand.model.names[j]
            low, high = limits[name]
            v = q[hand.model.joints[j].idx_q]
            assert low - 1e-12 <= v <= high + 1e-12, (kind, name, v, low, high)
    assert len(c.robot.closure.contacts) >= 3


def test_compare_human_tabulates_both_hands(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["grasp-plan", "paradigmatic", "sphere", "--compare-human", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    rows = _rows(out / "comparison.csv")
    from fundamental.analysis.quality import INDICES
    assert [r["index"] for r in rows] == list(INDICES)
    for r in rows:  # the printed table holds the written numbers
        assert any(line.split()[0] == r["index"] for line in printed.splitlines() if line.split())
    assert float(rows[[r["index"] for r in rows].index("epsilon")]["human"]) > 0
