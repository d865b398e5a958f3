"""The problems a sweep can run: each names its parameters (with defaults and units) and its
metrics, and evaluates a list of instances into rows, one per instance.

* ``allegro-compliance``: the Allegro hand holding a sphere (``studies.examples.allegro_sphere``)
  over finger flexion and stiffness: its grasp compliance (eigenvalues, trace, log-determinant)
  and the rank of the controllable internal forces. With a generated evaluator of the same
  model (``--evaluator DIR``) the instances of a task go through its C batch.
* ``talos-push``: TALOS's largest forward push per hand (rigid-body set, exact cones) over a
  crouch (the half-sitting leg flexion scaled, the soles kept on the floor), foot friction and
  the contact set beside the hands (sole corners or 6-D soles, braced by the knees or the torso).
* ``precision-tasks``: the precision grasp with a random n_q x n_s synergy matrix per instance
  (drawn from the instance's seed): the dimension of every named task.

An instance that fails gives a row with its status (``error``) and the message; the metrics of
that row are NaN, and the others go on. An instance the generated C computed but estimates
inaccurate (its code 5) keeps its metrics with the status ``inaccurate`` and the estimate.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from .. import checks
from ..errors import ParameterError


@dataclass(frozen=True)
class Parameter:
    """A swept parameter: its default and what it is (unit included); a parameter with
    ``choices`` takes one of those names instead of a number (a grid or fixed, never random).
    A number lies in ``low .. high`` (both included), above ``low`` if ``positive``, and within
    ``checks.MAX_MAGNITUDE`` in magnitude (the cap on every number of the API); a positive one
    (a stiffness, a friction coefficient) has a finite reciprocal. A design whose values leave
    the range is refused before any instance runs (every instance would be an error row).
    ``unit``: what a figure's axis says its values are in ("1": dimensionless; None: names)."""
    default: float | str
    meaning: str
    choices: tuple = ()
    low: float = -math.inf
    high: float = math.inf
    positive: bool = False
    unit: str | None = "1"

    def span(self) -> str:
        """The range in words ("" for any number)."""
        where = [f"above {self.low:g}" if self.positive else f"at least {self.low:g}"] if self.low > -math.inf else []
        return " and ".join(where + ([f"at most {self.high:g}"] if self.high < math.inf else []))

    def check(self, name: str, x: float) -> float:
        """``x`` if it is in this parameter's range, else ParameterError naming ``name``."""
        if self.positive and not x > self.low or not self.low <= x <= self.high:
            raise ParameterError(f"{name}: {x:g} is outside its range (a value {self.span()})")
        x = checks.real_scalar(x, name, -checks.MAX_MAGNITUDE, checks.MAX_MAGNITUDE)
        if self.positive and not math.isfinite(1 / x):  # a subnormal: its compliance (1 / k) is inf
            raise ParameterError(f"{name}: {x:g} is too small: its reciprocal overflows double precision")
        return x


@dataclass(frozen=True)
class Problem:
    """A sweepable problem: parameters, metrics (name -> meaning), the default metric, and
    whether a generated evaluator can run its instances (``codegen``: ``sweep(evaluator=...)``);
    each metric's unit (``units``, name -> unit; "1" dimensionless) and the metrics that take
    integer values (``integers``: ranks, dimensions, flags), for the figure."""
    name: str
    parameters: dict
    metrics: dict
    main: str
    evaluate: object  # (instances: list[dict], metrics: list, evaluator) -> list[dict]
    generated: bool = False
    units: dict | None = None
    integers: tuple = ()


INACCURATE = 5  # the generated C's code: outputs written, its accuracy estimate above its tolerance


def _rows(instances, metrics, one) -> list:
    """One row per instance: ``one(instance)`` gives its metrics; a failure is a row too."""
    out = []
    for inst in instances:
        try:
            values = one(inst)
            row = {m: float(values[m]) for m in metrics}
            row.update(status=values.get("status", "ok"), error=values.get("error", ""))
        except Exception as e:  # noqa: BLE001 - any failure of one instance is that row's result
            row = {m: float("nan") for m in metrics}
            row.update(status="error", error=f"{type(e).__name__}: {e}")
        out.append(row)
    return out


# -- the Allegro hand ------------------------------------------------------------------------------
@lru_cache(maxsize=1)
def _allegro_form():
    from ..canonical import canonical_form
    from ..studies import examples

    g = examples.allegro_sphere()
    return canonical_form(g.system())


def _compliance_metrics(C: np.ndarray, R_f: np.ndarray) -> dict:
    from ..core.tolerance import numeric_rank

    w = np.linalg.eigvalsh((C + C.T) / 2)
    return {"compliance_min_eig": w[0], "compliance_max_eig": w[-1], "compliance_trace": float(np.trace(C)),
            "compliance_logdet": float(np.sum(np.log(np.abs(w)))), "rank_R_f": numeric_rank(R_f)}


def _allegro(instances, metrics, evaluator=None) -> list:
    from ..studies import examples

    params = []
    for inst in instances:
        try:
            g = examples.allegro_sphere(k_q=inst["k_q"], k_c=inst["k_c"], squeeze=inst["squeeze"],
                                        flexion=inst["flexion"])
            params.append(g.parameters())
        except Exception as e:  # noqa: BLE001 - a bad instance is a row, not the end of the task
            params.append(e)
    computed = {}
    good = [k for k, p in enumerate(params) if not isinstance(p, Exception)]
    if evaluator is not None and good:  # the generated C, the whole task in one batch
        names = {i.name for i in evaluator.inputs}
        stacked = {k: np.stack([params[i][k] for i in good]) for k in params[good[0]] if k in names}
        out = evaluator.batch(stacked)
        for j, i in enumerate(good):
            computed[i] = (out.named("grasp_compliance")[j], out.named("controllable_internal_forces")[j],
                           out.status[j], out.problems.get(j))
    cf = _allegro_form()

    def one(k):
        p = params[k]
        if isinstance(p, Exception):
            raise p
        if k in computed:
            C, R_f, status, why = computed[k]
            if status == INACCURATE:  # the numbers are kept, and said to be inaccurate
                return {**_compliance_metrics(C, R_f), "status": "inaccurate",
                        "error": why or "the generated evaluator's accuracy estimate exceeds its tolerance"}
            if status:
                raise ParameterError(why or f"the generated evaluator returned code {status}")
        else:
            num = cf.evaluate(p)
            C, R_f = num.named("grasp_compliance"), num.named("controllable_internal_forces")
        return _compliance_metrics(C, R_f)
    return _rows(range(len(instances)), metrics, one)


# -- TALOS -----------------------------------------------------------------------------------------
LEG_PITCH = (3, 4, 5)  # hip pitch, knee, ankle pitch of TALOS's legs


@lru_cache(maxsize=8)
def _talos(crouch: float):
    """TALOS with the half-sitting leg flexion scaled by ``crouch``, soles back on the floor."""
    import pinocchio as pin

    from ..robots.humanoid import Humanoid

    ref = Humanoid("talos")
    q = ref.q.copy()
    m = ref.model
    for side in ("left", "right"):
        for j in LEG_PITCH:
            q[m.joints[m.getJointId(f"leg_{side}_{j}_joint")].idx_q] *= crouch
    data = m.createData()
    soles = [m.getFrameId(f) for f in ref.info["feet"]]

    def lowest(config):
        pin.framesForwardKinematics(m, data, config)
        return min(data.oMf[f].translation[2] for f in soles)
    q[2] += lowest(ref.q) - lowest(q)
    return Humanoid("talos", posture=q)


FEET = {"feet": "corners", "soles": "surface"}  # the sole models of Humanoid.feet
# Contact sets beside the pushing hands: sole corners or 6-D soles, braced by the knees against
# a support in front or by the torso against a wall behind
PUSH_CONTACTS = ("feet", "soles", "feet+knees", "feet+torso", "soles+torso")


def _push(instances, metrics, evaluator=None) -> list:
    from ..studies.locomanipulation import push

    def one(inst):
        if not 0.3 <= inst["crouch"] <= 1.6:
            raise ParameterError(f"crouch {inst['crouch']:g} is outside 0.3 .. 1.6 (the legs would not reach)")
        feet, *extra = inst["contacts"].split("+")
        r = push(_talos(round(inst["crouch"], 12)), mus=(inst["mu"],), sets=("rigid",), feet=FEET[feet],
                 extra=tuple(extra))[0]
        if r.force is None:
            raise ParameterError(f"no push: {r.binding}")
        row = {"push": r.force, "tipping": 1.0 if r.binding == "tipping" else 0.0}
        if r.accuracy is not None:  # the push kept, said inaccurate (as the generated C's code 5)
            row.update(status="inaccurate", error=f"push estimated accurate to {r.accuracy:.2e} N only")
        return row
    return _rows(instances, metrics, one)


# -- the precision grasp with random synergies -------------------------------------------------------
def _tasks(instances, metrics, evaluator=None) -> list:
    from ..analysis.tasks import all_named_tasks
    from ..studies import examples

    def one(inst):
        n_s = int(round(inst["n_s"]))
        if not 1 <= n_s <= 4:
            raise ParameterError(f"n_s {inst['n_s']:g}: a synergy matrix of the precision grasp has 1 to 4 columns")
        S = np.random.default_rng(inst["seed"]).standard_normal((4, n_s))
        g = examples.precision_grasp(synergies=S)
        tasks = all_named_tasks(g.system(), g.parameters())
        return {f"dim_{name}": t.dimension for name, t in tasks.items()}
    return _rows(instances, metrics, one)


def _task_metrics() -> dict:
    from ..analysis.tasks import named_tasks
    from ..models import grasp

    return {f"dim_{name}": f"dimension of the task {name} (0: not feasible)"
            for name in named_tasks(grasp("soft_synergy_elastic", n_w=3))}


#: the unit of the grasp compliance C_g's eigenvalues and trace: those of its blocks (C_g takes a
#: wrench, in N and N m, to a twist, in m and rad), in SI
COMPLIANCE_SI = "SI: m/N, 1/N and rad/(N m) by block"

PROBLEMS = {
    "allegro-compliance": Problem(
        "allegro-compliance",
        {"flexion": Parameter(0.5, "flexion of the index, middle and ring joints 1-3 (rad)", unit="rad"),
         "k_c": Parameter(1000.0, "contact stiffness (N/m)", low=0.0, positive=True, unit="N/m"),
         "k_q": Parameter(1.0, "joint stiffness (N m/rad)", low=0.0, positive=True, unit="N m/rad"),
         "squeeze": Parameter(1.0, "preload squeeze on each fingertip normal (N)", unit="N")},
        {"compliance_min_eig": "smallest eigenvalue of C_g (m/N or rad/(N m))",
         "compliance_max_eig": "largest eigenvalue of C_g", "compliance_trace": "trace of C_g",
         "compliance_logdet": "log |det C_g| (the compliance ellipsoid's log-volume, up to a constant)",
         "rank_R_f": "rank of the controllable internal forces"},
        "compliance_max_eig", _allegro, generated=True,
        units={"compliance_min_eig": COMPLIANCE_SI, "compliance_max_eig": COMPLIANCE_SI,
               "compliance_trace": COMPLIANCE_SI, "compliance_logdet": "1, of C_g in SI units", "rank_R_f": "1"},
        integers=("rank_R_f",)),
    "talos-push": Problem(
        "talos-push",
        {"crouch": Parameter(1.0, "half-sitting leg flexion scaled by this (1: half sitting; 0.3 .. 1.6)",
                             low=0.3, high=1.6),
         "mu": Parameter(0.5, "foot friction coefficient", low=0.0, positive=True),
         "contacts": Parameter("feet", "the contacts beside the hands: sole corners (feet) or 6-D soles (soles), "
                               "+knees against a support in front, +torso against a wall behind", PUSH_CONTACTS,
                               unit=None)},
        {"push": "largest forward push per hand (N), rigid-body set, exact cones",
         "tipping": "1 if tipping binds the push, 0 if slipping does"},
        "push", _push, units={"push": "N", "tipping": "1"}, integers=("tipping",)),
    "precision-tasks": Problem(
        "precision-tasks",
        {"n_s": Parameter(2.0, "columns of the random synergy matrix (1 to 4; a random value is rounded)",
                          low=0.5, high=4.5, positive=True)},  # what rounds to 1 .. 4
        None, "dim_internal", _tasks),
}


def problem(name: str) -> Problem:
    """A problem by name (``ParameterError`` naming the known ones)."""
    if not isinstance(name, str) or name not in PROBLEMS:
        raise ParameterError(f"problem: unknown sweep problem {name!r}; problems are {sorted(PROBLEMS)}")
    p = PROBLEMS[name]
    if p.metrics is None:  # the task names come from the model: built on first use
        metrics = _task_metrics()  # dimensions of tasks: integers, without a unit
        p = PROBLEMS[name] = replace(p, metrics=metrics, units=dict.fromkeys(metrics, "1"), integers=tuple(metrics))
    return p


def check_metrics(prob: Problem, metrics) -> list:
    """The metrics asked for, checked (default: every metric of the problem): a list or tuple of
    distinct metric names."""
    if metrics is None:
        return list(prob.metrics)
    if not isinstance(metrics, (list, tuple)):  # a text would be read letter by letter
        raise ParameterError(f"metrics: expected a list of metric names, got {type(metrics).__name__} {metrics!r}")
    metrics = list(metrics)
    seen = Counter(m for m in metrics if isinstance(m, str))
    repeated = sorted(m for m, n in seen.items() if n > 1)
    if repeated:
        raise ParameterError(f"metrics: {repeated} given more than once")
    unknown = [m for m in metrics if not isinstance(m, str) or m not in prob.metrics]
    if unknown or not metrics:
        raise ParameterError(f"metrics {unknown or '(none)'} are not metrics of {prob.name}; "
                             f"its metrics are {sorted(prob.metrics)}")
    return metrics
