"""Matrix and vector helpers in the column-vector convention (``M @ v``).

pyrr builds matrices for row vectors (``v @ M``); every function here returns the
transpose of what pyrr gives, so the maths reads like the textbooks and the tests.
Upload a matrix to GLSL with :func:`gl_bytes`, which writes it column-major.
"""

from __future__ import annotations

import math

import numpy as np
import pyrr

Matrix = np.ndarray
Vector = np.ndarray

# The OpenGL specification's cube-map table (4.5 core, table 8.19): for each face, in
# upload order, the major axis and the (sc, tc) coordinates as functions of the direction.
CUBE_FACE_NAMES: tuple[str, ...] = ("px", "nx", "py", "ny", "pz", "nz")


def gl_bytes(matrix: Matrix) -> bytes:
    """Return a 4x4 (or 3x3) column-vector matrix as GLSL's column-major float32 bytes."""
    return np.ascontiguousarray(np.asarray(matrix, dtype=np.float32).T).tobytes()


def translation(offset: Vector) -> Matrix:
    return pyrr.matrix44.create_from_translation(np.asarray(offset, dtype=np.float32)).T.astype(
        np.float32
    )


def scale(factors: Vector) -> Matrix:
    return pyrr.matrix44.create_from_scale(np.asarray(factors, dtype=np.float32)).T.astype(
        np.float32
    )


def rotation_x(degrees: float) -> Matrix:
    """Rotate counter-clockwise about +X when looking down the axis towards the origin."""
    return pyrr.matrix44.create_from_x_rotation(-math.radians(degrees)).T.astype(np.float32)


def rotation_y(degrees: float) -> Matrix:
    return pyrr.matrix44.create_from_y_rotation(-math.radians(degrees)).T.astype(np.float32)


def rotation_z(degrees: float) -> Matrix:
    return pyrr.matrix44.create_from_z_rotation(-math.radians(degrees)).T.astype(np.float32)


def rotation_xyz(degrees: Vector) -> Matrix:
    """Euler rotation applied X first, then Y, then Z (``Rz @ Ry @ Rx``)."""
    rx, ry, rz = (float(d) for d in degrees)
    return rotation_z(rz) @ rotation_y(ry) @ rotation_x(rx)


def perspective(fov_y_degrees: float, aspect: float, near: float, far: float) -> Matrix:
    """OpenGL's perspective projection (depth -1..1), the same matrix as pyrr's.

    Written out because the frame loop builds it every frame.
    """
    f = 1.0 / math.tan(math.radians(fov_y_degrees) / 2.0)
    depth = near - far
    return np.array(
        [
            [f / aspect, 0.0, 0.0, 0.0],
            [0.0, f, 0.0, 0.0],
            [0.0, 0.0, (far + near) / depth, 2.0 * far * near / depth],
            [0.0, 0.0, -1.0, 0.0],
        ],
        dtype=np.float32,
    )


def camera_rotation(yaw: float, pitch: float) -> Matrix:
    """World-from-camera rotation: pitch about +X, then yaw about +Y."""
    return rotation_y(yaw) @ rotation_x(pitch)


def view_matrix(position: Vector, yaw: float, pitch: float) -> Matrix:
    """Camera-from-world matrix; yaw = pitch = 0 looks down -Z with +Y up.

    The transpose of ``Ry(yaw) @ Rx(pitch)``, then the translation, written out with plain
    floats: the camera moves every frame, and a tiny numpy matmul can wake BLAS threads,
    which costs more than the rest of the frame's Python on a busy machine.
    """
    cy, sy = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    cp, sp = math.cos(math.radians(pitch)), math.sin(math.radians(pitch))
    rows = ((cy, 0.0, -sy), (sy * sp, cp, cy * sp), (sy * cp, -sp, cy * cp))
    x, y, z = (float(v) for v in position)
    return np.array(
        [[r[0], r[1], r[2], -(r[0] * x + r[1] * y + r[2] * z)] for r in rows]
        + [[0.0, 0.0, 0.0, 1.0]],
        dtype=np.float32,
    )


def forward_vector(yaw: float, pitch: float) -> Vector:
    """Where the camera looks: ``camera_rotation(yaw, pitch) @ (0, 0, -1)``, in closed form."""
    cy, sy = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    cp, sp = math.cos(math.radians(pitch)), math.sin(math.radians(pitch))
    return np.array([-sy * cp, sp, -cy * cp], dtype=np.float32)


def right_vector(yaw: float) -> Vector:
    """The camera's right on the ground plane: ``rotation_y(yaw) @ (1, 0, 0)``."""
    return np.array(
        [math.cos(math.radians(yaw)), 0.0, -math.sin(math.radians(yaw))], dtype=np.float32
    )


def texture_matrix(repeat: float, rotation_degrees: float) -> Matrix:
    """Scale texture coordinates by ``repeat`` after rotating them about +Z.

    Closed form of ``scale(repeat) @ rotation_z(degrees)``: it is rebuilt every frame.
    """
    c = repeat * math.cos(math.radians(rotation_degrees))
    s = repeat * math.sin(math.radians(rotation_degrees))
    return np.array(
        [[c, -s, 0.0, 0.0], [s, c, 0.0, 0.0], [0.0, 0.0, repeat, 0.0], [0.0, 0.0, 0.0, 1.0]],
        dtype=np.float32,
    )


def cube_face_directions(face: int, size: int) -> np.ndarray:
    """Unit direction through the centre of each texel of one cube-map face.

    ``face`` is the upload index (+X, -X, +Y, -Y, +Z, -Z). Row 0 of the result is the
    image's top row, which is uploaded first and so lands at t = 0. Returns an array of
    shape (size, size, 3): [row, column] -> direction, per the specification's table.
    """
    centres = (np.arange(size, dtype=np.float64) + 0.5) / size * 2.0 - 1.0
    sc, tc = np.meshgrid(centres, centres)  # sc varies along columns, tc along rows
    one = np.ones_like(sc)
    if face == 0:
        d = (one, -tc, -sc)
    elif face == 1:
        d = (-one, -tc, sc)
    elif face == 2:
        d = (sc, one, tc)
    elif face == 3:
        d = (sc, -one, -tc)
    elif face == 4:
        d = (sc, -tc, one)
    elif face == 5:
        d = (-sc, -tc, -one)
    else:
        raise ValueError(f"cube face index must be 0..5, got {face}")
    v = np.stack(d, axis=-1)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)
