"""Write ``models/justina.urdf`` from the thesis' data.

Run: ``python models/make_justina_urdf.py``.

The arm joints are placed directly from the DH table in ``optgrasp.dh``: joint
i sits at DH frame i-1 with axis z, and the fixed part of DH row i-1
(``Rz(offset) Tz(d) Tx(a) Rx(alpha)``) is its origin, so the URDF chain and the
DH chain agree to rounding. Geometry is made of primitives sized like the
servos and links; masses come from the servo data sheets and the 1.8 kg arm.
The left arm is the mirror image of the right one (y -> -y): placements are
conjugated by the reflection and joint axes become ``-M axis``, so the same
joint angles give mirrored postures and the same limits apply.

Values marked ASSUMED in the output are not in the source work.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "src"))

from optgrasp.dh import JUSTINA_ARM, MIRROR_Y  # noqa: E402

RPM = 2 * math.pi / 60
# servo: (no-load speed rad/s, stall torque N.m, mass kg, box x y z m)
SERVOS = {
    "MX-106": (45 * RPM, 8.4, 0.153, (0.0402, 0.0651, 0.046)),
    "MX-64": (63 * RPM, 6.0, 0.126, (0.0402, 0.0611, 0.041)),
    "MX-28": (55 * RPM, 2.5, 0.072, (0.0356, 0.0506, 0.0355)),
}
ARM_SERVOS = ["MX-106", "MX-106", "MX-64", "MX-106", "MX-106", "MX-64", "MX-28"]
ARM_MASS = 1.8
FINGER_LENGTH = 0.09  # ASSUMED (facts: until measured)
MAX_OPENING = 0.10  # ASSUMED, between the fingertips' inner faces
FINGER_THICKNESS = 0.012
FINGER_PIVOT_Y = 0.045
FINGER_PIVOT_Z = 0.085
GRIP_CENTER_Z = 0.130
FINGER_MASS = 0.015  # ASSUMED
# structure mass per arm link (kg, ASSUMED split of 1.8 kg minus the servos)
STRUCTURE = [0.06, 0.03, 0.22, 0.03, 0.17, 0.02]


def fmt(x: float) -> str:
    r = repr(float(x))
    return "0" if r in ("0.0", "-0.0") else r


def vec(v) -> str:
    return " ".join(fmt(x) for x in v)


def rpy_from_matrix(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if abs(math.cos(pitch)) < 1e-12:
        return math.atan2(-R[1, 2], R[1, 1]), pitch, 0.0
    return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])


def rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                              math.cos(y), math.sin(y))
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def pose(xyz=(0, 0, 0), rpy=(0, 0, 0)) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rpy_matrix(*rpy)
    T[:3, 3] = xyz
    return T


def origin(T: np.ndarray) -> str:
    return f'<origin xyz="{vec(T[:3, 3])}" rpy="{vec(rpy_from_matrix(T[:3, :3]))}"/>'


def box_inertia(m: float, size) -> tuple[float, float, float]:
    x, y, z = size
    return m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12


class Writer:
    def __init__(self, mirror: bool = False) -> None:
        self.lines: list[str] = []
        self.mirror = mirror

    def place(self, T: np.ndarray) -> np.ndarray:
        return MIRROR_Y @ T @ MIRROR_Y if self.mirror else T

    def axis(self, a) -> np.ndarray:
        a = np.asarray(a, float)
        return -(MIRROR_Y[:3, :3] @ a) if self.mirror else a

    def link(self, name: str, shapes=(), mass: float = 0.0, com=(0, 0, 0), inertia_box=None,
             material: str = "grey") -> None:
        out = [f'  <link name="{name}">']
        if mass > 0:
            ix, iy, iz = box_inertia(mass, inertia_box or (0.05, 0.05, 0.05))
            c = self.place(pose(com))[:3, 3]
            out += [
                "    <inertial>",
                f'      <origin xyz="{vec(c)}" rpy="0 0 0"/>',
                f'      <mass value="{fmt(mass)}"/>',
                f'      <inertia ixx="{fmt(ix)}" ixy="0" ixz="0" iyy="{fmt(iy)}" iyz="0" '
                f'izz="{fmt(iz)}"/>',
                "    </inertial>",
            ]
        for T, geom in shapes:
            for tag in ("visual", "collision"):
                out.append(f"    <{tag}>")
                out.append(f"      {origin(self.place(T))}")
                out.append(f"      <geometry>{geom}</geometry>")
                if tag == "visual":
                    out.append(f'      <material name="{material}"/>')
                out.append(f"    </{tag}>")
        out.append("  </link>")
        self.lines += out

    def joint(self, name: str, kind: str, parent: str, child: str, T: np.ndarray,
              axis=None, limits=None, comment: str = "") -> None:
        if comment:
            self.lines.append(f"  <!-- {comment} -->")
        out = [f'  <joint name="{name}" type="{kind}">',
               f"    {origin(self.place(T))}",
               f'    <parent link="{parent}"/>',
               f'    <child link="{child}"/>']
        if axis is not None:
            out.append(f'    <axis xyz="{vec(self.axis(axis))}"/>')
        if limits is not None:
            lo, hi, effort, velocity = limits
            out.append(f'    <limit lower="{fmt(lo)}" upper="{fmt(hi)}" effort="{fmt(effort)}" '
                       f'velocity="{fmt(velocity)}"/>')
        out.append("  </joint>")
        self.lines += out


def box(size) -> str:
    return f'<box size="{vec(size)}"/>'


def cylinder(radius: float, length: float) -> str:
    return f'<cylinder radius="{fmt(radius)}" length="{fmt(length)}"/>'


def write_arm(side: str) -> list[str]:
    """Links and joints of one arm, from torso_link to the fingertips."""
    w = Writer(mirror=(side == "left"))
    p = f"{side}_arm"
    y = -0.225
    mount = pose((0, y, 0.40), (math.pi / 2, math.pi / 2, 0))
    w.link(f"{p}_base")
    w.joint(f"{p}_mount", "fixed", "torso_link", f"{p}_base", mount,
            comment=f"{side} arm base = DH frame 0")
    tab = JUSTINA_ARM.table
    parent = f"{p}_base"
    fixed = np.eye(4)
    for i, (d, a, alpha, off) in enumerate(tab):
        servo = ARM_SERVOS[i]
        speed, torque, smass, ssize = SERVOS[servo]
        if i == 0:
            torque *= 2  # two MX-106 in master/slave on one axis
            smass *= 2
        link = f"{p}_link{i + 1}"
        shapes = [(np.eye(4), box(ssize))]
        structure = STRUCTURE[i] if i < len(STRUCTURE) else 0.0
        com = (0, 0, 0)
        if a > 0:  # shoulder offset along x
            shapes.append((pose((a / 2, 0, 0)), box((a, 0.04, 0.04))))
            com = (a / 2, 0, 0)
        if d > 0 and i < 6:  # upper arm and forearm along z
            shapes.append((pose((0, 0, d / 2)), cylinder(0.025, d - 0.05)))
            com = (0, 0, d / 2)
        mass = smass + structure
        if i == 6:  # wrist servo + palm carrying the two gripper servos
            gsize = SERVOS["MX-28"][3]
            palm = (gsize[0], 2 * FINGER_PIVOT_Y + 0.02, 0.05)  # as thick as the servos
            shapes.append((pose((0, 0, FINGER_PIVOT_Z - palm[2] / 2)), box(palm)))
            shapes.append((pose((0, FINGER_PIVOT_Y, FINGER_PIVOT_Z - 0.02)), box(gsize)))
            shapes.append((pose((0, -FINGER_PIVOT_Y, FINGER_PIVOT_Z - 0.02)), box(gsize)))
            mass = smass + 2 * SERVOS["MX-28"][2] + 0.007
            com = (0, 0, 0.04)
        w.link(link, shapes, mass=mass, com=com,
               inertia_box=(0.06, 0.06, max(d, a, 0.06)), material="dynamixel")
        w.joint(f"{p}_j{i + 1}", "revolute", parent, link, fixed, axis=(0, 0, 1),
                limits=(JUSTINA_ARM.lower[i], JUSTINA_ARM.upper[i], torque, speed),
                comment=f"joint {i + 1}: {'2 x ' if i == 0 else ''}{servo}")
        fixed = pose((a * math.cos(off), a * math.sin(off), d), (alpha, 0, off))
        parent = link
    # fixed now holds row 7: the tool point 0.165 m beyond the wrist centre
    w.link(f"{side}_tool")
    w.joint(f"{side}_tool_joint", "fixed", parent, f"{side}_tool", fixed,
            comment="tool frame at the DH end-effector point: z = approach, y = closing")
    w.link(f"{side}_grip_center")
    w.joint(f"{side}_grip_center_joint", "fixed", parent, f"{side}_grip_center",
            pose((0, 0, GRIP_CENTER_Z)), comment="grip centre of the robot description")
    opening = math.asin((MAX_OPENING / 2 + FINGER_THICKNESS / 2 - FINGER_PIVOT_Y) / FINGER_LENGTH)
    closed = math.asin(FINGER_PIVOT_Y / FINGER_LENGTH)
    speed, torque, _, _ = SERVOS["MX-28"]
    for name, sign in (("a", 1.0), ("b", -1.0)):
        link = f"{side}_finger_{name}"
        finger = (0.02, FINGER_THICKNESS, FINGER_LENGTH)
        w.link(link, [(pose((0, 0, FINGER_LENGTH / 2)), box(finger))], mass=FINGER_MASS,
               com=(0, 0, FINGER_LENGTH / 2), inertia_box=finger, material="finger")
        w.joint(f"{side}_finger_{name}_joint", "revolute", parent, link,
                pose((0, sign * FINGER_PIVOT_Y, FINGER_PIVOT_Z)), axis=(sign, 0, 0),
                limits=(-opening, closed, torque, speed),
                comment="finger (MX-28); positive closes; ASSUMED finger length and opening")
    return w.lines


def write_head() -> list[str]:
    w = Writer()
    w.link("head_pan_link", [(pose((0, 0, 0.02)), box((0.05, 0.06, 0.04)))], mass=0.15,
           inertia_box=(0.05, 0.06, 0.04), material="dynamixel")
    w.joint("head_pan", "revolute", "torso_link", "head_pan_link", pose((0, 0, 0.60)),
            axis=(0, 0, 1), limits=(-1.5708, 1.5708, 2.5, 5.0),
            comment="head pan; limits, effort and speed ASSUMED")
    w.link("head_tilt_link", [(pose((0, -0.04, 0)), box((0.05, 0.08, 0.04)))], mass=0.15,
           inertia_box=(0.05, 0.08, 0.04), material="dynamixel")
    w.joint("head_tilt", "revolute", "head_pan_link", "head_tilt_link",
            pose((0, 0, 0.055), (-1.57, 0, 0)), axis=(0, 0, 1),
            limits=(-0.9, 1.2, 2.5, 5.0),
            comment="head tilt, positive looks down; limits, effort and speed ASSUMED")
    kinect = (0.28, 0.04, 0.065)
    w.link("camera_optical", [(pose((0, 0, -0.02)), box(kinect))], mass=0.44,
           inertia_box=kinect, material="kinect")
    w.joint("kinect_joint", "fixed", "head_tilt_link", "camera_optical",
            pose((0, -0.08, 0), (0, 1.5708, 0)),
            comment="Kinect; this frame is the optical frame: z forward, x right, y down")
    return w.lines


def build() -> str:
    w = Writer()
    w.link("base_link", [(pose((0, 0, 0.15)), cylinder(0.25, 0.30))], mass=20.0,
           com=(0, 0, 0.15), inertia_box=(0.5, 0.5, 0.3), material="base")
    torso = [(pose((-0.05, 0, 0.0)), box((0.16, 0.30, 0.90))),
             (pose((0, 0, 0.525)), cylinder(0.03, 0.15))]  # neck up to the head pan joint
    w.link("torso_link", torso, mass=8.0,
           com=(-0.05, 0, 0), inertia_box=(0.16, 0.30, 0.90), material="base")
    w.joint("torso_joint", "fixed", "base_link", "torso_link", pose((0, 0, 0.80)),
            comment="torso fixed at its mounting height")
    body = w.lines + write_head() + write_arm("right") + write_arm("left")
    materials = {
        "grey": "0.6 0.6 0.6 1", "base": "0.25 0.27 0.32 1", "dynamixel": "0.12 0.12 0.12 1",
        "finger": "0.85 0.45 0.10 1", "kinect": "0.05 0.05 0.05 1",
    }
    head = ['<?xml version="1.0"?>',
            "<!-- Generated by models/make_justina_urdf.py from the thesis' DH table, joint",
            "     limits, mounting and servo data; do not edit by hand. -->",
            '<robot name="justina">']
    head += [f'  <material name="{k}"><color rgba="{v}"/></material>' for k, v in
             materials.items()]
    return "\n".join(head + body + ["</robot>", ""])


def main() -> None:
    (HERE / "justina.urdf").write_text(build())


if __name__ == "__main__":
    main()
