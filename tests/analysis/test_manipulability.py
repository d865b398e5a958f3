"""Manipulability ellipsoids against independent decompositions."""

import numpy as np
import pytest

import fundamental as F
from fundamental import examples
from fundamental.analysis.manipulability import ellipsoids
from fundamental.figures import ellipsoids as plot


@pytest.mark.parametrize("name, kwargs", [("precision-grasp", {}), ("power-grasp", {}),
                                          ("precision-grasp", {"synergies": examples.TWO_SYNERGIES})])
def test_ellipsoid_axes_against_eigen_decompositions(name, kwargs):
    g = examples.load(name, **kwargs)
    p, sys = g.parameters(), g.system()
    ells = ellipsoids(sys, p)
    command = sys.default_inputs[-1]
    R_u = F.numeric_canonical_form(sys, p).map("u", command)  # dense reference
    W = -F.numeric_canonical_form(sys, p, ("u", command)).map("w_e", command)
    for e, A in ((ells["kinematic"], R_u), (ells["force"], W)):
        w = np.sort(np.sqrt(np.clip(np.linalg.eigvalsh(A @ A.T), 0, None)))[::-1]
        w = w[w > 1e-9 * w[0]]
        assert np.allclose(np.sort(e.semi_axes)[::-1], w, rtol=1e-8)
        # boundary points A x (|x| = 1, x in the row space) satisfy y^T (A A^T)^+ y = 1
        x = np.linalg.pinv(A, rcond=1e-9) @ A @ np.random.default_rng(0).standard_normal(A.shape[1])
        y = A @ (x / np.linalg.norm(x))
        assert np.isclose(y @ np.linalg.pinv(A @ A.T, rcond=1e-9) @ y, 1.0)
        r = e.dimension
        unit = {1: 2.0, 2: np.pi, 3: 4 * np.pi / 3}[r] if r <= 3 else None
        if unit:
            assert np.isclose(e.volume, unit * np.prod(e.semi_axes))


def test_synergies_shrink_the_kinematic_ellipsoid_dimension(tmp_path):
    full = ellipsoids(*(lambda g: (g.system(), g.parameters()))(examples.load("precision-grasp")))
    syn = ellipsoids(*(lambda g: (g.system(), g.parameters()))(
        examples.load("precision-grasp", synergies=examples.TWO_SYNERGIES)))
    assert full["kinematic"].dimension == 3 and syn["kinematic"].dimension == 1
    plot({"fully actuated": full, "two synergies": syn}, tmp_path / "e.png", planar=True)
    assert (tmp_path / "e.png").read_bytes()[:4] == b"\x89PNG"


def test_belts_are_extra_jacobian_columns_along_the_phalanx():
    """A belt slides its contact point along the phalanx: its J column is the contact frame's
    x axis (tangent) in that contact's rows and zero elsewhere."""
    plain, belted = examples.active_surface_gripper(None), examples.active_surface_gripper("all")
    Jp, Jb = plain.parameters()["J"], belted.parameters()["J"]
    assert np.allclose(Jb[:, :4], Jp) and Jb.shape == (8, 8)
    for i in range(4):
        col = np.zeros(8)
        col[2 * i] = 1.0  # (f_x, f_y) rows of contact i: tangent = contact x axis
        assert np.allclose(Jb[:, 4 + i], col)


def test_design_comparison_reports_the_gain_of_the_belts(tmp_path, capsys):
    from fundamental.cli import main
    from fundamental.studies.designs import compare_designs as compare

    text, results = compare(tmp_path / "d.png")
    plain, belts = results["plain (4 joints)"]["kinematic"], results["all belts (+4)"]["kinematic"]
    direct = ellipsoids(*(lambda g: (g.system(), g.parameters()))(examples.active_surface_gripper("all")))
    assert np.isclose(belts.volume, direct["kinematic"].volume)
    assert f"{belts.volume / plain.volume:6.2f}x" in text and (tmp_path / "d.png").exists()
    assert main(["design"]) == 0 and "all belts (+4)" in capsys.readouterr().out


def test_spatial_ellipsoid_projections(tmp_path):
    pytest.importorskip("pinocchio")
    full = examples.load("allegro-sphere")
    syn = examples.load("allegro-sphere", synergies="two")
    ells = {"full": ellipsoids(full.system(), full.parameters()), "two": ellipsoids(syn.system(), syn.parameters())}
    assert ells["full"]["kinematic"].dimension == 6 and ells["two"]["kinematic"].dimension == 2
    plot(ells, tmp_path / "s.png", planar=False)
    assert (tmp_path / "s.png").stat().st_size > 10_000


def test_ellipsoid_of_refuses_hostile_maps():
    """The ellipsoid of diag(3, 2) has those semi-axes and volume pi 3 2; bad maps are refused."""
    from fundamental.analysis.manipulability import ellipsoid_of

    e = ellipsoid_of(np.diag([3.0, 2.0]), "kinematic")
    assert np.allclose(np.sort(e.semi_axes), [2.0, 3.0]) and abs(e.volume - 6 * np.pi) < 1e-12
    for value in (True, "a", np.ones(3), [[True, 0.0]], [[np.nan, 1.0]], [[1 + 2j]]):
        with pytest.raises(F.ParameterError, match=r"^a\b"):
            ellipsoid_of(value, "kinematic")
    with pytest.raises(F.ParameterError, match=r"^kind\b"):
        ellipsoid_of(np.eye(2), None)


def test_the_design_plot_path_is_checked_before_the_work(tmp_path):
    from fundamental.studies.designs import compare_designs

    (tmp_path / "link.png").symlink_to(tmp_path / "elsewhere.png")
    for target, pattern in ((tmp_path, "is a folder"), (tmp_path / "link.png", "symbolic link"),
                            (tmp_path / "missing" / "d.png", "does not exist")):
        with pytest.raises(F.FundamentalError, match=rf"^plot_path .*{pattern}"):
            compare_designs(target)
    assert not (tmp_path / "elsewhere.png").exists()
