"""The planner's constraint in C (manifold.constraint, codegen.compile_function): the generated
residual, Jacobian and forces against the CasADi equations evaluated the planner's other way
(pinocchio's chart, the equations' own function), the Jacobian against a finite difference; a
plan with the C constraint whose every state the CasADi equations verify; evaluators of another
grasp, edited ones and ones that fail mid-plan refused by name; the compiled folder as a cache
that neither a stale source nor an edited library fools."""

import warnings

import casadi as ca
import numpy as np
import pytest

import codegen
import fundamental as F
from fundamental.errors import NonFiniteResult, ParameterError
from fundamental.manifold import EquilibriumEquations, chart_function, plan
from fundamental.manifold import planning as P
from fundamental.manifold.constraint import point_size
from fundamental.robots import kinematics as K
from fundamental.robots.hands import rot_z


@pytest.fixture(scope="module")
def eqs():
    return EquilibriumEquations(F.examples.load("precision-grasp"))


@pytest.fixture(scope="module")
def compiled(eqs, tmp_path_factory):
    return codegen.compile_function(chart_function(eqs), tmp_path_factory.mktemp("constraint"))


def goal(eqs, angle=0.2, dy=-0.3):
    return K.pose(rot_z(angle), eqs.pose_ref[:3, 3] + [0.0, dy, 0.0])


def _points(eqs, count, seed=0):
    """Random points near the reference: the pose chart, the joints and the inputs moved."""
    chart = P._Chart(eqs, [eqs.command], eqs.reference().inputs)
    rng = np.random.default_rng(seed)
    base = chart.point(chart.encode(eqs.reference()))
    return chart, [base + 0.05 * rng.standard_normal(base.size) for _ in range(count)]


def test_the_generated_constraint_agrees_with_the_casadi_equations_on_random_states(eqs, compiled):
    chart, points = _points(eqs, 8)
    for p in points:
        r, J, f = compiled(p)
        r0, J0, f0 = chart.equations(p)  # the equations' own function at the state pinocchio's chart decodes
        assert np.abs(r - r0).max() <= 1e-10 * max(np.abs(r0).max(), 1.0)
        assert np.abs(J - J0).max() <= 1e-10 * np.abs(J0).max()
        assert np.abs(f - f0).max() <= 1e-10 * np.abs(f0).max()


def test_the_generated_jacobian_is_the_residuals_derivative(eqs, compiled):
    """Central differences of the generated residual, column by column (error of h^2)."""
    _, points = _points(eqs, 3, seed=1)
    h = 1e-6
    for p in points:
        J = compiled(p)[1]
        fd = np.column_stack([(compiled(p + h * e)[0] - compiled(p - h * e)[0]) / (2 * h)
                              for e in np.eye(point_size(eqs))])
        assert np.abs(J - fd).max() <= 1e-5 * np.abs(J).max()


def test_the_chart_exp_is_pinocchios_at_and_near_zero():
    """The rotation of the chart (series below SMALL_ANGLE, Rodrigues above) against pinocchio's
    exp3, and its right Jacobian against Jexp3, finite at zero."""
    import pinocchio as pin

    from fundamental.manifold.constraint import exp_so3

    phi = ca.SX.sym("phi", 3)
    fn = ca.Function("e", [phi], list(exp_so3(phi)) + [ca.jacobian(exp_so3(phi)[0], phi)])
    for v in (np.zeros(3), [1e-5, 0.0, 0.0], [3e-4, -2e-4, 1e-4], [0.3, -0.2, 0.9]):
        R, Jr, dR = (np.array(a) for a in fn(np.asarray(v, dtype=float)))
        assert np.abs(R - pin.exp3(np.asarray(v, dtype=float))).max() < 1e-13
        assert np.abs(Jr - pin.Jexp3(np.asarray(v, dtype=float))).max() < 1e-12
        assert np.all(np.isfinite(dR))


def test_a_plan_with_the_generated_constraint_is_verified_state_by_state(eqs, compiled):
    g = goal(eqs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # OMPL's seed, once per process
        out = plan(eqs, g, friction=1.5, time_limit=30, constraint=compiled)
    assert out.solved and len(out.equilibria) > 10
    tol = out.tolerance
    for e in out.equilibria:  # each state evaluated again here, by the equations themselves
        v = eqs.evaluate(e)
        assert np.abs(v["r"]).max() <= tol
        assert eqs.friction_margins(v["f"], 1.5).min() >= 0
    assert np.abs(out.equilibria[-1].pose - g).max() < 1e-6


def test_an_evaluator_of_another_grasp_is_refused_by_name(eqs, tmp_path):
    other = EquilibriumEquations(F.examples.load("precision-grasp", synergies=np.eye(4)[:, :2]))
    wrong = codegen.compile_function(chart_function(other), tmp_path)
    with pytest.raises(ParameterError, match=rf"^constraint {wrong.name}: its r at the start has shape \(\d+,\), "
                                             r"expected \(7,\) for 7 unknowns, points of 14 values"):
        plan(eqs, goal(eqs), friction=1.5, constraint=wrong)


class _Edited:
    """A constraint that changes one output of the true one (by ``change``) after ``after`` calls."""

    def __init__(self, inner, change, after=0):
        self.inner, self.change, self.after, self.calls = inner, change, after, 0
        self.name = "edited"

    def __call__(self, point):
        self.calls += 1
        out = list(self.inner(point))
        return self.change(out) if self.calls > self.after else out


def _scaled_jacobian(out):
    out[1] = out[1] * (1 + 1e-4)
    return out


def test_an_evaluator_that_disagrees_is_refused_before_planning(eqs, compiled):
    for change, what in ((_scaled_jacobian, "jacobian"), (lambda o: [o[0] + 1e-3, o[1], o[2]], "r"),
                         (lambda o: [o[0], o[1], -o[2]], "f")):
        with pytest.raises(ParameterError, match=f"^constraint edited: its {what} disagrees with the equations of "
                                                 "precision-grasp .* at the start"):
            plan(eqs, goal(eqs), friction=1.5, constraint=_Edited(compiled, change))
    for bad, why in ((lambda o: [o[0], o[1], np.full(o[2].shape, np.nan)], "its f at the start is not finite"),
                     (lambda o: (o[0], o[1]), r"expected \(r, jacobian, f\) at the start")):
        with pytest.raises(ParameterError, match=f"^constraint edited: {why}"):
            plan(eqs, goal(eqs), friction=1.5, constraint=_Edited(compiled, bad))
    with pytest.raises(ParameterError, match="^constraint: expected a callable point"):
        plan(eqs, goal(eqs), constraint=lambda p: None)  # no name: not a Constraint


def _raises(error):
    def change(out):
        raise error
    return change


def test_a_constraint_that_fails_mid_plan_stops_it_with_its_name(eqs, compiled):
    """Right at the start and the goal, then raising, NaN or Ctrl-C: the planner stops, and the
    failure is raised once OMPL has returned (a later plan still runs)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(ParameterError, match="^constraint edited: raised RuntimeError while planning: boom"):
            plan(eqs, goal(eqs), friction=1.5, constraint=_Edited(compiled, _raises(RuntimeError("boom")), after=2))
        with pytest.raises(NonFiniteResult, match="^constraint edited: a non-finite value at a point"):
            plan(eqs, goal(eqs), friction=1.5,
                 constraint=_Edited(compiled, lambda o: [o[0] * np.nan, o[1], o[2]], after=2))
        interrupted = _Edited(compiled, _raises(KeyboardInterrupt()), after=5)
        with pytest.raises(KeyboardInterrupt):
            plan(eqs, goal(eqs), friction=1.5, constraint=interrupted)
        assert interrupted.calls == 6  # stopped at the first interruption
        assert plan(eqs, goal(eqs), friction=1.5, time_limit=30, constraint=compiled).solved


def test_the_compiled_folder_is_a_cache_neither_a_stale_source_nor_an_edited_library_fools(tmp_path):
    x = ca.SX.sym("x", 2)
    one = ca.Function("twice", [x], [2 * x, ca.vertcat(x[0] * x[1], x[1]) @ x.T], ["x"], ["y", "M"])
    f = codegen.compile_function(one, tmp_path)
    y, M = f(np.array([1.0, 3.0]))
    assert y.tolist() == [2.0, 6.0] and M.tolist() == [[3.0, 9.0], [3.0, 9.0]]  # x0 x1 x^T, x1 x^T
    (tmp_path / "twice.c").write_text("int twice;")  # an edited source: written again from the function
    assert codegen.compile_function(one, tmp_path)(np.array([1.0, 3.0]))[0].tolist() == [2.0, 6.0]
    other = ca.Function("twice", [x], [3 * x, x @ x.T], ["x"], ["y", "M"])  # the same name, new code
    assert codegen.compile_function(other, tmp_path)(np.array([1.0, 3.0]))[0].tolist() == [3.0, 9.0]
    assert len(list(tmp_path.glob("libtwice-*.so"))) == 1  # the older library removed
    lib = next(tmp_path.glob("libtwice-*.so"))
    lib.write_bytes(lib.read_bytes() + b"\0")
    with pytest.raises(ParameterError, match="^work_dir: .*libtwice-.* is not the library built from twice.c"):
        codegen.compile_function(other, tmp_path)
    with pytest.raises(ParameterError, match=r"^twice: input x: expected shape \(2, 1\), got \(3,\)"):
        f(np.zeros(3))
    with pytest.raises(ParameterError, match="^fn: expected a casadi.Function"):
        codegen.compile_function("twice", tmp_path)


@pytest.mark.slow(reason="builds the Allegro equations and compiles their constraint (18k instructions, 5 to 8 s "
                         "on two shared cores), then plans")
def test_the_allegro_hand_turns_its_sphere_by_0_3_rad_through_the_generated_constraint(tmp_path):
    from scipy.spatial.transform import Rotation

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        eqs = EquilibriumEquations(F.examples.load("allegro-sphere"))
        c = codegen.compile_function(chart_function(eqs), tmp_path)
        g = eqs.pose_ref.copy()
        g[:3, :3] = Rotation.from_rotvec([0.0, 0.3, 0.0]).as_matrix() @ g[:3, :3]  # about z, hold finds none past 0.1
        out = plan(eqs, g, friction=1.0, time_limit=60, constraint=c)
    assert out.solved
    for e in out.equilibria:
        v = eqs.evaluate(e)
        assert np.abs(v["r"]).max() <= out.tolerance and eqs.friction_margins(v["f"], 1.0).min() >= 0
    assert np.abs(out.equilibria[-1].pose - g).max() < 1e-6
