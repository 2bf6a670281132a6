"""The robot: a pinocchio model of one serial arm, its tool frame and its limits.

``load_robot()`` gives Justina's right arm from ``models/justina.urdf``;
``load_robot(urdf=..., base=..., tip=...)`` any serial arm. Every joint that is
not on the path from ``base`` to ``tip`` is locked (at zero, or at the value
given in ``locked``), so ``q`` holds the arm's joints only. Poses are 4x4
homogeneous arrays in the ``base`` frame, metres and radians.
"""

from __future__ import annotations

import difflib
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from optgrasp import dh
from optgrasp.chain import SerialChain, chain_from_pinocchio
from optgrasp.errors import InvalidInput, ModelError, UnknownFrame

ARMS = ("right", "left")
HEAD_JOINTS = ("head_pan", "head_tilt")
CAMERA_FRAME = "camera_optical"


def models_dir() -> Path:
    """Folder of the shipped robot models (inside the wheel, or the source tree)."""
    packaged = Path(__file__).resolve().parent / "_models"
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parents[2] / "models"


def justina_urdf() -> Path:
    """Path of Justina's URDF."""
    return models_dir() / "justina.urdf"


class _SubChain:
    """A reduced pinocchio model from ``base`` to ``tip`` with its own workspace."""

    def __init__(self, full: pin.Model, base: str, tip: str, locked: Mapping[str, float]):
        for name in (base, tip):
            _check_frame(full, name)
        base_id, tip_id = full.getFrameId(base), full.getFrameId(tip)
        base_joint, tip_joint = full.frames[base_id].parentJoint, full.frames[tip_id].parentJoint
        tip_path = list(full.supports[tip_joint])
        base_path = list(full.supports[base_joint])
        if tip_path[: len(base_path)] != base_path:
            raise InvalidInput(f"tip frame {tip!r} is not below base frame {base!r} in the tree")
        keep = [j for j in tip_path if j not in base_path]
        if not keep:
            raise InvalidInput(f"no joint between base frame {base!r} and tip frame {tip!r}")
        for j in keep:
            if full.joints[j].nq != 1 or full.joints[j].nv != 1:
                raise InvalidInput(
                    f"joint {full.names[j]!r} ({full.joints[j].shortname()}) is not a bounded "
                    "revolute or prismatic joint; only those are supported"
                )
        q_ref = pin.neutral(full)
        for name, value in locked.items():
            if not full.existJointName(name):
                raise UnknownFrame(f"locked joint {name!r} does not exist; "
                                   f"joints: {', '.join(full.names[1:])}")
            jid = full.getJointId(name)
            if jid in keep:
                raise InvalidInput(f"locked joint {name!r} is on the chain "
                                   f"from {base!r} to {tip!r}")
            q_ref[full.joints[jid].idx_q] = float(value)
        lock = [j for j in range(1, full.njoints) if j not in keep]
        self.model = pin.buildReducedModel(full, lock, q_ref) if lock else full.copy()
        self.data = self.model.createData()
        self.base_id = self.model.getFrameId(base)
        self.tip_id = self.model.getFrameId(tip)
        q0 = pin.neutral(self.model)
        pin.framesForwardKinematics(self.model, self.data, q0)
        # the base is fixed in the world: every joint above it is locked
        self.world_T_base = self.data.oMf[self.base_id].homogeneous.copy()
        self.base_T_world = np.linalg.inv(self.world_T_base)
        self.R_base_world = self.base_T_world[:3, :3].copy()

    def pose(self, frame_id: int, q: NDArray[np.float64]) -> NDArray[np.float64]:
        pin.forwardKinematics(self.model, self.data, q)
        world_T_frame = pin.updateFramePlacement(self.model, self.data, frame_id).homogeneous
        return self.base_T_world @ world_T_frame


class Robot:
    """One serial arm over pinocchio (model built once, data reused).

    Attributes: ``nq``, ``joint_names``, ``lower``/``upper`` (rad or m),
    ``velocity_limit`` (rad/s), ``effort_limit`` (N.m), ``base_frame``,
    ``tip_frame``, ``model``/``data`` (pinocchio), ``dh`` (Justina's
    :class:`~optgrasp.dh.DHChain` or ``None``), ``arm`` (``"right"``, ``"left"``
    or ``None`` for other robots).
    """

    def __init__(self, urdf: Path, base: str, tip: str, locked: Mapping[str, float],
                 arm: str | None = None):
        self.urdf = urdf
        self.full_model = _build_model(urdf)
        self._arm = _SubChain(self.full_model, base, tip, locked)
        self.model, self.data = self._arm.model, self._arm.data
        self.base_frame, self.tip_frame = base, tip
        self.arm = arm
        self.name = self.full_model.name
        self.nq = self.model.nq
        self.joint_names = tuple(self.model.names[1:])
        self.lower = self.model.lowerPositionLimit.copy()
        self.upper = self.model.upperPositionLimit.copy()
        self.velocity_limit = self.model.velocityLimit.copy()
        self.effort_limit = self.model.effortLimit.copy()
        for arr in (self.lower, self.upper, self.velocity_limit, self.effort_limit):
            arr.flags.writeable = False
        bad = [n for n, lo, hi in zip(self.joint_names, self.lower, self.upper, strict=True)
               if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi)]
        if bad:
            raise ModelError(f"{urdf}: joints without finite limits lower < upper: {bad}")
        self.dh = dh.JUSTINA_ARM if arm is not None else None
        self._head: _SubChain | None = None

    def __repr__(self) -> str:
        return (f"Robot({self.name!r}, nq={self.nq}, base={self.base_frame!r}, "
                f"tip={self.tip_frame!r})")

    # -- configurations -----------------------------------------------------------------
    def check_q(self, q: ArrayLike, name: str = "q") -> NDArray[np.float64]:
        """``q`` as a float array of shape ``(nq,)``; raises :class:`InvalidInput` otherwise."""
        try:
            arr = np.asarray(q, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidInput(f"{name} is not a numeric joint vector: {q!r}") from exc
        if arr.shape != (self.nq,):
            raise InvalidInput(f"{name} must have shape ({self.nq},) for {self.name}'s "
                               f"{self.nq} joints, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            bad = [self.joint_names[i] for i in np.flatnonzero(~np.isfinite(arr))]
            raise InvalidInput(f"{name} contains NaN or inf at {bad}: {arr.tolist()}")
        return arr

    def within_limits(self, q: ArrayLike, tol: float = 0.0) -> bool:
        """True when every joint of ``q`` is within its limits (``tol`` widens them)."""
        q = self.check_q(q)
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))

    @property
    def mid(self) -> NDArray[np.float64]:
        """Mid-range configuration (rad)."""
        return 0.5 * (self.lower + self.upper)

    def random_q(self, n: int, rng: np.random.Generator) -> NDArray[np.float64]:
        """``n`` configurations uniform within the limits, shape ``(n, nq)``."""
        return rng.uniform(self.lower, self.upper, size=(n, self.nq))

    # -- kinematics ---------------------------------------------------------------------
    def fk(self, q: ArrayLike) -> NDArray[np.float64]:
        """Tool pose (4x4) in the base frame."""
        return self._arm.pose(self._arm.tip_id, self.check_q(q))

    def fk_unchecked(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """:meth:`fk` without the input check, for hot loops: ``q`` must already be a finite
        float64 array of shape ``(nq,)`` (anything else is undefined behaviour)."""
        return self._arm.pose(self._arm.tip_id, q)

    def frame_pose(self, name: str, q: ArrayLike) -> NDArray[np.float64]:
        """Pose (4x4) of frame or link ``name`` in the base frame at configuration ``q``."""
        _check_frame(self.model, name)
        return self._arm.pose(self.model.getFrameId(name), self.check_q(q))

    def jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        """Tool Jacobian ``(6, nq)``: rows (linear; angular) velocity of the tool origin,
        both expressed in base-frame axes."""
        q = self.check_q(q)
        J = pin.computeFrameJacobian(self.model, self.data, q, self._arm.tip_id,
                                     pin.LOCAL_WORLD_ALIGNED)
        R = self._arm.R_base_world
        return np.vstack((R @ J[:3], R @ J[3:]))

    @cached_property
    def chain(self) -> SerialChain:
        """The arm as plain data, for vectorised and symbolic kinematics."""
        return chain_from_pinocchio(self.model, self._arm.world_T_base, self._arm.tip_id)

    def fk_batch(self, Q: ArrayLike) -> NDArray[np.float64]:
        """Tool poses for many configurations ``(N, nq)`` at once: ``(N, 4, 4)``."""
        Q = np.asarray(Q, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != self.nq:
            raise InvalidInput(f"configurations must have shape (N, {self.nq}), got {Q.shape}")
        bad = ~np.isfinite(Q).all(axis=1)
        if bad.any():
            raise InvalidInput(f"configurations have NaN or inf at row(s) "
                               f"{np.flatnonzero(bad)[:5].tolist()}")
        return self.chain.fk(Q)

    @property
    def arm_origin(self) -> NDArray[np.float64]:
        """Position (m, base frame) of the arm's first joint: where "nearest" is measured from."""
        return self.chain.placements[0][:3, 3].copy()

    @property
    def dh_base_pose(self) -> NDArray[np.float64]:
        """Pose of the DH base frame (arm base, DH frame 0) in the base frame (Justina only)."""
        if self.arm is None:
            raise InvalidInput(f"{self.name} has no DH description")
        return self.frame_pose(f"{self.arm}_arm_base", np.zeros(self.nq))

    def dh_fk(self, q: ArrayLike) -> NDArray[np.float64]:
        """Tool pose from the DH table, in the DH base frame (Justina only; vectorised)."""
        if self.dh is None:
            raise InvalidInput(f"{self.name} has no DH description")
        T = self.dh.fk(q)
        return dh.mirror_pose(T) if self.arm == "left" else T

    # -- head and camera ----------------------------------------------------------------
    def camera_pose(self, pan: float = 0.0, tilt: float = 0.0) -> NDArray[np.float64]:
        """Pose (4x4) of the camera optical frame (z forward, x right, y down) in the
        base frame for the head angles ``pan`` and ``tilt`` (rad; positive tilt looks down)."""
        head = self._head_chain()
        q = np.array([pan, tilt], dtype=float)
        if not np.all(np.isfinite(q)):
            raise InvalidInput(f"head angles must be finite, got pan={pan!r}, tilt={tilt!r}")
        lo, hi = head.model.lowerPositionLimit, head.model.upperPositionLimit
        if np.any(q < lo) or np.any(q > hi):
            raise InvalidInput(f"head angles pan={pan}, tilt={tilt} outside the limits "
                               f"pan [{lo[0]}, {hi[0]}], tilt [{lo[1]}, {hi[1]}]")
        return head.pose(head.tip_id, q)

    def _head_chain(self) -> _SubChain:
        if self._head is None:
            if not all(self.full_model.existJointName(j) for j in HEAD_JOINTS) or \
                    not self.full_model.existFrame(CAMERA_FRAME):
                raise InvalidInput(f"{self.name} has no pan/tilt head "
                                   f"with a {CAMERA_FRAME!r} frame")
            self._head = _SubChain(self.full_model, self.base_frame, CAMERA_FRAME, {})
        return self._head


def load_robot(urdf: str | Path | None = None, base: str | None = None, tip: str | None = None,
               arm: str = "right", locked: Mapping[str, float] | None = None) -> Robot:
    """Load a robot arm.

    With no ``urdf``, Justina's ``arm`` ("right" or "left") from
    ``models/justina.urdf`` (base ``base_link``, tip ``{arm}_tool``). With a
    ``urdf``, ``tip`` names the tool frame and ``base`` defaults to the root
    link. ``locked`` gives values (rad or m) for joints off the chain.
    """
    if urdf is None:
        if arm not in ARMS:
            raise InvalidInput(f"arm must be one of {ARMS}, got {arm!r}")
        return Robot(justina_urdf(), base or "base_link", tip or f"{arm}_tool", locked or {},
                     arm=arm if tip in (None, f"{arm}_tool") and base in (None, "base_link")
                     else None)
    path = Path(urdf)
    if tip is None:
        raise InvalidInput(f"tip= (the tool frame) is required for a custom URDF ({path})")
    model = _build_model(path)
    return Robot(path, base or model.frames[1].name, tip, locked or {})


_MODEL_CACHE: dict[tuple[str, float], pin.Model] = {}


def _build_model(path: Path) -> pin.Model:
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"URDF file not found: {str(path)!r}")
    key = (str(path.resolve()), path.stat().st_mtime)
    if key not in _MODEL_CACHE:
        try:
            root = ET.parse(path).getroot()
        except ET.ParseError as exc:
            raise ModelError(f"malformed URDF {str(path)!r}: {exc}") from exc
        if root.tag != "robot":
            raise ModelError(f"malformed URDF {str(path)!r}: root element is <{root.tag}>, "
                             "not <robot>")
        try:
            _MODEL_CACHE[key] = pin.buildModelFromUrdf(str(path))
        except (ValueError, RuntimeError) as exc:
            raise ModelError(f"malformed URDF {str(path)!r}: {exc}") from exc
    return _MODEL_CACHE[key]


def _check_frame(model: pin.Model, name: str) -> None:
    if not isinstance(name, str) or not model.existFrame(name):
        names = [f.name for f in model.frames]
        close = difflib.get_close_matches(str(name), names, n=3)
        hint = f"; did you mean {', '.join(map(repr, close))}?" if close else ""
        raise UnknownFrame(f"unknown frame {name!r} in {model.name}{hint}")
