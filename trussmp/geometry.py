"""Small geometric helpers shared by the truss model, the step graph and the collision scene."""

from __future__ import annotations

import numpy as np


def rot_z_to(d: np.ndarray) -> np.ndarray:
    """Rotation matrix whose local z axis is the unit vector along ``d``.

    FCL, coal and trimesh cylinders and capsules run along their local z.
    Written without ``np.cross`` (slow on small arrays).
    """
    d = np.asarray(d, dtype=float)
    z = d / np.sqrt(d @ d)
    if abs(z[0]) < 0.9:
        # x = normalise((1,0,0) x z)
        x = np.array([0.0, -z[2], z[1]])
    else:
        # x = normalise((0,1,0) x z)
        x = np.array([z[2], 0.0, -z[0]])
    x /= np.sqrt(x @ x)
    y = np.array([z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]])
    return np.column_stack([x, y, z])


def rot_z_to_many(d: np.ndarray) -> np.ndarray:
    """Vectorised :func:`rot_z_to` for an (n, 3) array of directions -> (n, 3, 3)."""
    d = np.asarray(d, dtype=float)
    z = d / np.linalg.norm(d, axis=1, keepdims=True)
    use_x = np.abs(z[:, 0]) < 0.9
    x = np.where(
        use_x[:, None],
        np.stack([np.zeros(len(z)), -z[:, 2], z[:, 1]], axis=1),
        np.stack([z[:, 2], np.zeros(len(z)), -z[:, 0]], axis=1),
    )
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=2)


def rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """Rotation from roll, pitch, yaw in radians (URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll))."""
    r, p, y = (float(a) for a in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )
