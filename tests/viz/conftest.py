"""Stand-ins for the grasp plan (not yet in the package) and a small demo scene."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest

# Side grasp of a juice box at (0.47, -0.2) on the 0.75 m table, approach along +x
# (solved once with optgrasp.ik.solve_ik; the tests only use robot.fk of these).
Q_GRASP = np.array([0.3899, 0.3164, -0.8248, 1.1141, -1.5556, -0.6424, -0.9555])
Q_PREGRASP = np.array([0.1083, 0.4057, -0.7616, 1.4694, -1.5357, -0.715, -1.1227])


@dataclass(frozen=True)
class Candidate:
    grasp_pose: np.ndarray
    cost: float


@dataclass(frozen=True, eq=False)
class Plan:
    """The documented fields of a GraspPlan."""

    success: bool
    grasp_pose: np.ndarray | None
    pregrasp_pose: np.ndarray | None
    q: np.ndarray | None
    q_pregrasp: np.ndarray | None
    cost: float
    family: str = "side"
    alternatives: tuple[Any, ...] = field(default_factory=tuple)


@dataclass(frozen=True, eq=False)
class LinearTrajectory:
    """Straight joint-space motion from ``q0`` to ``q1`` in ``duration`` s."""

    q0: np.ndarray
    q1: np.ndarray
    duration: float

    def sample(self, dt: float):
        t = np.arange(0.0, self.duration + 1e-12, dt)
        if t[-1] < self.duration - 1e-12:
            t = np.append(t, self.duration)
        s = (t / self.duration)[:, None] if self.duration > 0 else np.ones((t.size, 1))
        q = (1 - s) * self.q0 + s * self.q1
        return t, q, np.gradient(q, axis=0)


@dataclass(frozen=True, eq=False)
class ArrayTrajectory:
    """A trajectory that returns fixed samples (to inject bad values)."""

    t: np.ndarray
    q: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def sample(self, dt: float):
        return self.t, self.q, np.zeros_like(self.q)


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def make_plan(robot, n_alternatives: int = 6) -> Plan:
    G = robot.fk(Q_GRASP)
    P = robot.fk(Q_PREGRASP)
    centre = G[:3, 3]
    alts = []
    for k in range(n_alternatives):
        a = (k - (n_alternatives - 1) / 2) * 0.35
        T = rot_z(a)
        A = G.copy()
        A[:3, :3] = T[:3, :3] @ G[:3, :3]
        A[:3, 3] = centre + T[:3, :3] @ (G[:3, 3] - centre)
        alts.append(Candidate(A, cost=1.0 + abs(a)))
    return Plan(True, G, P, Q_GRASP.copy(), Q_PREGRASP.copy(), 1.0, alternatives=tuple(alts))


@pytest.fixture(scope="session")
def synthetic():
    from optgrasp.perception.synthetic import make_scene, place

    return make_scene([place("juice box", 0.47, -0.2), place("milk drink", 0.6, 0.05)], rng=0)


@pytest.fixture(scope="session")
def perceived(synthetic):
    from optgrasp.perception import perceive

    return perceive(synthetic.cloud)


@pytest.fixture(scope="session")
def plan(robot):
    return make_plan(robot)


@pytest.fixture(scope="session")
def trajectory():
    return LinearTrajectory(Q_PREGRASP, Q_GRASP, 2.0)


BROWSER_CANDIDATES = ("chromium-headless-shell", "chromium", "chromium-browser")


def find_browser() -> str | None:
    import os
    import shutil

    for name in BROWSER_CANDIDATES:
        path = shutil.which(name) or (f"/usr/bin/{name}" if os.path.exists(f"/usr/bin/{name}")
                                      else None)
        if path:
            return path
    return None


@pytest.fixture(scope="session")
def screenshot(tmp_path_factory):
    """``screenshot(html_path) -> (H, W, 3) uint8`` rendered by headless Chromium
    (software WebGL, no network); skips when no browser is installed."""
    import subprocess

    from PIL import Image

    browser = find_browser()
    if browser is None:
        pytest.skip("no headless Chromium (apt package chromium-headless-shell) installed")

    def shoot(html_path, budget_ms: int = 5000) -> np.ndarray:
        """``html_path``: a local file, or an ``http://127.0.0.1`` URL."""
        work = tmp_path_factory.mktemp("browser")
        png = work / "out.png"
        cmd = [browser, "--headless", "--no-sandbox", "--use-angle=swiftshader",
               "--enable-unsafe-swiftshader", "--window-size=800,600",
               f"--virtual-time-budget={budget_ms}", "--disable-background-networking",
               "--disable-component-update", "--no-first-run", "--disable-sync",
               "--hide-scrollbars", f"--user-data-dir={work / 'profile'}",
               f"--screenshot={png}",
               str(html_path) if str(html_path).startswith("http://127.0.0.1:")
               else f"file://{html_path}"]
        done = subprocess.run(cmd, capture_output=True, timeout=120)
        if not png.exists():
            raise AssertionError(f"{browser} wrote no screenshot (exit {done.returncode}): "
                                 f"{done.stderr.decode(errors='replace')[-2000:]}")
        return np.asarray(Image.open(png).convert("RGB"))

    return shoot


def orange_mask(img: np.ndarray) -> np.ndarray:
    """Pixels of the fingers' orange (URDF 0.85 0.45 0.10) under any shading."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (r > 90) & (r - g > 45) & (g - b > 25) & (g > 0.3 * r) & (g < 0.75 * r)


def dark_mask(img: np.ndarray) -> np.ndarray:
    """Near-black, grey pixels: the Dynamixel servo boxes (URDF 0.12 0.12 0.12)."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    hi = np.maximum(np.maximum(r, g), b)
    lo = np.minimum(np.minimum(r, g), b)
    return (hi < 60) & (hi - lo < 20)


@pytest.fixture(scope="session")
def standins():
    """The stand-in classes and helpers above, for test modules (importlib mode)."""
    from types import SimpleNamespace

    return SimpleNamespace(Candidate=Candidate, Plan=Plan, make_plan=make_plan,
                           LinearTrajectory=LinearTrajectory, ArrayTrajectory=ArrayTrajectory,
                           Q_GRASP=Q_GRASP, Q_PREGRASP=Q_PREGRASP, orange_mask=orange_mask,
                           dark_mask=dark_mask)


@pytest.fixture(scope="session")
def shared_data():
    from pathlib import Path

    path = Path(__file__).resolve().parents[2].parent / "shared" / "data"
    if not (path / "mosd" / "learn" / "learn0.pcd").is_file():
        pytest.skip(f"real clouds not found in {path}")
    return path
