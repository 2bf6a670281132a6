"""``solve_ik``: one entry point over the geometric, NLP and QP solvers.

Solvers are built once per robot and settings and reused, so a loop over
targets pays the set-up (and, for the NLP, the compilation) only once.
"""

from __future__ import annotations

import math
import operator
import weakref
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from optgrasp.errors import InvalidInput
from optgrasp.ik.cost import CostWeights
from optgrasp.ik.geometric import GeometricIK
from optgrasp.ik.nlp import NlpIK
from optgrasp.ik.qp import QpIK
from optgrasp.ik.result import (
    ORIENTATION_TOLERANCE,
    POSITION_TOLERANCE,
    IKResult,
    IKStatus,
    check_target,
)
from optgrasp.profile import profile_of

METHODS = ("auto", "geometric", "nlp", "qp")
#: the geometric search of ``solve_ik`` unless its options name one
DEFAULT_SEARCH = "golden"

_SOLVERS: weakref.WeakKeyDictionary[Any, dict] = weakref.WeakKeyDictionary()


def has_geometric(robot) -> bool:
    """True when the closed-form solver applies (the robot's profile says so)."""
    return profile_of(robot).closed_form_ik


def get_solver(robot, method: str, position_tolerance: float = POSITION_TOLERANCE,
               orientation_tolerance: float = ORIENTATION_TOLERANCE, **options):
    """The cached solver object of ``method`` for ``robot`` with these settings."""
    if method not in METHODS[1:]:
        raise InvalidInput(f"unknown IK method {method!r}; choose one of {METHODS}")
    key = (method, float(position_tolerance), float(orientation_tolerance),
           tuple(sorted((k, _key(v)) for k, v in options.items())))
    cache = _SOLVERS.setdefault(robot, {})
    solver = cache.get(key)
    if solver is None:
        tol = {"position_tolerance": position_tolerance,
               "orientation_tolerance": orientation_tolerance}
        if method == "geometric":
            solver = GeometricIK(robot, **tol, **options)
        elif method == "nlp":
            solver = NlpIK(robot, **tol, **options)
        else:
            solver = QpIK(robot, **tol, **options)
        cache[key] = solver
    return solver


def _key(value):
    try:
        hash(value)
        return value
    except TypeError:            # e.g. a Workspace: the same object means the same setting
        return ("id", id(value))


def check_tolerances(position_tolerance: float, orientation_tolerance: float) -> dict:
    """The solver keywords of a position (m) and orientation (rad) tolerance; InvalidInput
    unless both are finite numbers > 0."""
    for name, v in (("position_tolerance", position_tolerance),
                    ("orientation_tolerance", orientation_tolerance)):
        if (isinstance(v, bool) or not isinstance(v, (int, float, np.number))
                or not 0 < v < math.inf):
            raise InvalidInput(f"{name} must be a finite number > 0, got {v!r}")
    return {"position_tolerance": position_tolerance,
            "orientation_tolerance": orientation_tolerance}


def check_seed(robot, seed: ArrayLike, name: str = "seed") -> NDArray[np.float64]:
    """``seed`` as a float array ``(nq,)`` within ``robot``'s joint limits (rad or m);
    :class:`InvalidInput` naming the joints otherwise."""
    if type(seed) is np.ndarray and seed.dtype == np.float64 and seed.shape == (robot.nq,):
        lo, hi = _limit_lists(robot)
        # NaN fails every comparison and goes on to the message below
        if all(map(operator.le, lo, s := seed.tolist())) and all(map(operator.le, s, hi)):
            return seed
    seed = robot.check_q(seed, name)
    out = (seed < robot.lower) | (seed > robot.upper)
    if out.any():
        bad = [robot.joint_names[i] for i in np.flatnonzero(out)]
        raise InvalidInput(f"{name} is outside the joint limits at {bad}: {seed.tolist()}")
    return seed


_LIMITS: weakref.WeakKeyDictionary[Any, tuple[list[float], list[float]]] = \
    weakref.WeakKeyDictionary()


def _limit_lists(robot) -> tuple[list[float], list[float]]:
    lims = _LIMITS.get(robot)
    if lims is None:
        lims = _LIMITS[robot] = (robot.lower.tolist(), robot.upper.tolist())
    return lims


_DEFAULT_TOL = {"position_tolerance": POSITION_TOLERANCE,
                "orientation_tolerance": ORIENTATION_TOLERANCE}


def solve_ik(robot, target: ArrayLike, method: str = "auto", seed: ArrayLike | None = None,
             weights: CostWeights | None = None, *,
             position_tolerance: float = POSITION_TOLERANCE,
             orientation_tolerance: float = ORIENTATION_TOLERANCE, **options) -> IKResult:
    """Joint angles (rad) that put ``robot``'s tool at ``target`` (4x4 pose in the base frame).

    ``method``: ``"geometric"`` (Justina only, closed form), ``"nlp"`` (CasADi,
    any serial arm), ``"qp"`` (differential IK iterated to convergence), or
    ``"auto"`` (geometric on Justina with the NLP as fallback, the NLP
    elsewhere). ``seed`` (rad, within the limits) starts the iterative solvers;
    ``weights`` sets the cost. Tolerances are in metres and radians; extra
    ``options`` go to the solver's constructor (the geometric solver runs the
    compiled ``search="golden"`` unless they say otherwise). Bad input raises
    :class:`~optgrasp.errors.InvalidInput`; an unreachable target comes back
    as a result with status ``unreachable`` or ``no_convergence``.
    """
    if method not in METHODS:
        raise InvalidInput(f"unknown IK method {method!r}; choose one of {METHODS}")
    target = check_target(target)
    if seed is not None:
        seed = check_seed(robot, seed)
    if weights is not None and not isinstance(weights, CostWeights):
        raise InvalidInput(f"weights must be a CostWeights, got {type(weights).__name__}")
    if position_tolerance is POSITION_TOLERANCE and orientation_tolerance is \
            ORIENTATION_TOLERANCE:
        tol = _DEFAULT_TOL
    else:
        tol = check_tolerances(position_tolerance, orientation_tolerance)
    if method == "geometric":
        options.setdefault("search", DEFAULT_SEARCH)
    if method != "auto":
        return get_solver(robot, method, **tol, **options).solve(target, seed, weights,
                                                                 validate=False)
    if not has_geometric(robot):
        return get_solver(robot, "nlp", **tol, **options).solve(target, seed, weights,
                                                                validate=False)
    res = get_solver(robot, "geometric", **tol, search=DEFAULT_SEARCH).solve(
        target, seed, weights, validate=False)
    if res.status is not IKStatus.NO_CONVERGENCE:
        return res
    fallback = get_solver(robot, "nlp", **tol, **options).solve(
        target, res.q if seed is None else seed, weights, validate=False)
    return fallback if fallback.success else res
