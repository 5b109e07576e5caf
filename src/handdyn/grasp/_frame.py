r"""The contact frame at a point of an object's surface (MLS §5.2): origin at the contact point, z axis the inward
normal, and a deterministic choice of the tangent axes."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, check_finite
from ..errors import InputError

__all__ = ["contact_frame"]

_PARALLEL = 0.9  # |z_x| at or above this: the reference axis +x is too close to the normal, +y is used instead
_TINY = 1e-12  # a normal (or x_axis) shorter than this is zero


def _first(mask: np.ndarray) -> tuple[int, ...]:
    """The index of the first True of a batch mask."""
    return tuple(int(i) for i in np.argwhere(mask)[0])


def _unit(a: FloatArray, name: str) -> FloatArray:
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name}: expected finite directions, got a NaN or inf at index "
                         f"{_first(~np.all(np.isfinite(a), axis=-1))}")
    r = np.linalg.norm(a, axis=-1, keepdims=True)
    if np.any(r < _TINY):
        raise InputError(f"{name}: expected nonzero directions, got a zero vector at index {_first(r[..., 0] < _TINY)}")
    return a / r


def contact_frame(point: ArrayLike, normal: ArrayLike, x_axis: ArrayLike | None = None, *, outward: bool = False
                  ) -> FloatArray:
    r"""The contact frame :math:`g_{oc}` at ``point`` with its z axis along the inward normal (MLS §5.2).

    .. math::

        z = \frac{n}{\lVert n\rVert},\quad x = \frac{a - (a\cdot z)z}{\lVert a - (a\cdot z)z\rVert},\quad y = z\times x,
        \quad g_{oc} = \begin{bmatrix} x & y & z & \text{point}\\ 0 & 0 & 0 & 1\end{bmatrix}

    The tangent reference *a* is ``x_axis`` if given, else +x (object frame) unless the normal is within about 26°
    of ±x (:math:`|z_x| \ge 0.9`), where +y is used instead: a deterministic choice, continuous except across that
    switch. (:meth:`handdyn.HandObjectSystem.from_fingertips` and the scene loader make the same choice.)

    Parameters
    ----------
    point : array-like, shape (..., 3)
        The contact point in the object frame.
    normal : array-like, shape (..., 3)
        The inward normal (into the object; need not be unit). With ``outward=True``, the outward normal (what
        :meth:`handdyn.shapes.Shape.closest_point` returns), which is negated.
    x_axis : array-like, shape (..., 3), optional
        The tangent reference *a*; it must not be parallel to the normal.
    outward : bool

    Returns
    -------
    ndarray, shape (..., 4, 4)
        Broadcast over the leading axes of the arguments.

    Raises
    ------
    InputError
        A zero or non-finite normal (or x_axis), or an x_axis along the normal, naming the argument and index.

    Examples
    --------
    A contact on top of a box, normal pointing down into it:

    >>> import handdyn as hd
    >>> g = hd.contact_frame([0.0, 0.0, 0.05], [0.0, 0.0, -1.0])
    >>> g[:3, :3].tolist()
    [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]
    """
    p = as_array(point, "point", (3,))
    check_finite(p, "point")
    n = as_array(normal, "normal", (3,))
    z = _unit(-n if outward else n, "normal")
    if x_axis is None:
        use_y = np.abs(z[..., :1]) >= _PARALLEL
        a = np.where(use_y, np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0]))
    else:
        a = _unit(as_array(x_axis, "x_axis", (3,)), "x_axis")
    x = a - np.sum(a * z, axis=-1, keepdims=True) * z
    r = np.linalg.norm(x, axis=-1, keepdims=True)
    if np.any(r < 1e-9):
        bad = np.argwhere(r[..., 0] < 1e-9)
        raise InputError(f"x_axis: expected a direction not along the contact normal, got one parallel to it at index "
                         f"{tuple(int(i) for i in bad[0])}")
    x = x / r
    shape = np.broadcast_shapes(p.shape[:-1], z.shape[:-1], x.shape[:-1])
    g = np.zeros((*shape, 4, 4))
    g[..., :3, 0] = x
    g[..., :3, 1] = np.cross(z, x)
    g[..., :3, 2] = z
    g[..., :3, 3] = p
    g[..., 3, 3] = 1.0
    return g
