"""Gaussian RBF networks (23), a small reusable component.

    rho_i(x) = exp(-||xn - c_i||^2 / (2 s^2)) / (sqrt(2 pi) s),     xn = 2 (x - lo)/(hi - lo) - 1

Inputs are normalised to [-1, 1] over the admissible ranges ``[lo, hi]`` of Table 1;
centres ``c_i`` and width ``s`` are in normalised units. The normalisation constant is
read as ``1/(sqrt(2 pi) s)`` (erratum E12: the printed ``1/sqrt(2 pi s)`` is ambiguous).
Basis values are positive and bounded by ``1/(sqrt(2 pi) s)``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from fahv_analysis.kernel import kernel
from fahv_analysis.system.blocks.base import BlockParameterError, check_array, check_positive


@kernel
def rbf_normalise(x, lower, upper):
    """Inputs mapped to [-1, 1] over ``[lower, upper]`` (same dtype as ``x``)."""
    xn = np.empty(lower.shape[0], dtype=x.dtype)
    for j in range(lower.shape[0]):
        xn[j] = 2.0 * (x[j] - lower[j]) / (upper[j] - lower[j]) - 1.0
    return xn


@kernel
def rbf_value_normalised(xn, centres, width, i):
    """Value of basis function ``i`` at a normalised input ``xn``."""
    d2 = 0.0 * xn[0]
    for j in range(centres.shape[1]):
        d = xn[j] - centres[i, j]
        d2 = d2 + d * d
    return np.exp(-d2 / (2.0 * width * width)) / (np.sqrt(2.0 * np.pi) * width)


@kernel
def rbf_basis_value(x, centres, lower, upper, width, i):
    """Value of basis function ``i`` at input ``x`` (1-D array)."""
    return rbf_value_normalised(rbf_normalise(x, lower, upper), centres, width, i)


@kernel
def rbf_basis_into(x, centres, lower, upper, width, out):
    """Write the basis vector ``xi(x)`` into ``out``."""
    xn = rbf_normalise(x, lower, upper)
    for i in range(centres.shape[0]):
        out[i] = rbf_value_normalised(xn, centres, width, i)


@kernel
def rbf_square_norm(x, centres, lower, upper, width):
    """``xi(x)^T xi(x)`` without allocating the basis vector."""
    xn = rbf_normalise(x, lower, upper)
    s = 0.0 * x[0]
    for i in range(centres.shape[0]):
        r = rbf_value_normalised(xn, centres, width, i)
        s = s + r * r
    return s


@kernel
def rbf_dot(w, x, centres, lower, upper, width):
    """``w^T xi(x)``."""
    xn = rbf_normalise(x, lower, upper)
    s = 0.0 * x[0]
    for i in range(centres.shape[0]):
        s = s + w[i] * rbf_value_normalised(xn, centres, width, i)
    return s


@kernel
def network_from_packed(p, k):
    """``(centres, lower, upper, width)`` of a network packed at ``p[k:]`` by
    :attr:`RBFNetwork.packed`."""
    n_centres = int(p[k])
    n_in = int(p[k + 1])
    width = p[k + 2]
    lower = p[k + 3 : k + 3 + n_in]
    upper = p[k + 3 + n_in : k + 3 + 2 * n_in]
    a = k + 3 + 2 * n_in
    centres = p[a : a + n_centres * n_in].reshape((n_centres, n_in))
    return centres, lower, upper, width


@dataclass(frozen=True)
class RBFNetwork:
    """An RBF network's structure: centres, width and input normalisation.

    Attributes
    ----------
    name : str
        E.g. ``xi_V``.
    inputs : tuple of str
        Names of the input signals, in order.
    centres : ndarray, shape (N, n)
        Centres in normalised units.
    lower, upper : ndarray, shape (n,)
        Input ranges mapped to [-1, 1].
    width : float
        Width ``s`` in normalised units.
    """

    name: str
    inputs: tuple[str, ...]
    centres: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    width: float

    def __post_init__(self) -> None:
        n = len(self.inputs)
        c = check_array(self.name, "centres", self.centres, (None, n))
        lo = check_array(self.name, "lower", self.lower, (n,))
        hi = check_array(self.name, "upper", self.upper, (n,))
        if np.any(lo >= hi):
            raise BlockParameterError(
                f"block {self.name!r}: parameter 'lower/upper': limits reversed ({lo} >= {hi})"
            )
        if c.shape[0] < 1:
            raise BlockParameterError(f"block {self.name!r}: parameter 'centres': no centres")
        object.__setattr__(self, "centres", c)
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "width", check_positive(self.name, "width", self.width))

    @property
    def size(self) -> int:
        """Number of basis functions N."""
        return int(self.centres.shape[0])

    @cached_property
    def packed(self) -> np.ndarray:
        """The network as one float vector ``[N, n, s, lower, upper, centres]`` (read by
        :func:`network_from_packed`)."""
        n = len(self.inputs)
        return np.concatenate(
            [[self.size, n, self.width], self.lower, self.upper, self.centres.ravel()]
        )

    @property
    def peak(self) -> float:
        """Upper bound of every basis value, ``1/(sqrt(2 pi) s)``."""
        return 1.0 / (np.sqrt(2.0 * np.pi) * self.width)

    def basis(self, x: np.ndarray) -> np.ndarray:
        """Basis vectors ``xi(x)`` for inputs of shape ``(..., n)``: shape ``(..., N)``."""
        x = np.asarray(x, dtype=float)
        if x.shape[-1] != len(self.inputs):
            raise ValueError(f"{self.name}: inputs need a trailing dimension {len(self.inputs)}")
        xn = 2.0 * (x - self.lower) / (self.upper - self.lower) - 1.0
        d2 = np.sum((xn[..., None, :] - self.centres) ** 2, axis=-1)
        return np.exp(-d2 / (2.0 * self.width**2)) / (np.sqrt(2.0 * np.pi) * self.width)


def grid_network(
    name: str, inputs: tuple[str, ...], lower, upper, points_per_axis: int, width: float
) -> RBFNetwork:
    """Network with centres on a uniform grid over [-1, 1] in every input.

    Parameters
    ----------
    name : str
        Name of the network (e.g. ``xi_V``).
    inputs : tuple of str
        Names of the input signals, in order.
    lower, upper : sequence of float
        Range of each input mapped to [-1, 1] (units of the inputs).
    points_per_axis : int
        Grid points per input (1 puts a single centre at 0).
    width : float
        Width ``s`` of the Gaussians in normalised units [-], > 0.
    """
    n = int(points_per_axis)
    if n < 1 or n != points_per_axis:
        raise BlockParameterError(
            f"block {name!r}: parameter 'points_per_axis': {points_per_axis!r}"
            " must be a whole number >= 1"
        )
    axis = np.array([0.0]) if n == 1 else np.linspace(-1.0, 1.0, n)
    centres = np.array(list(itertools.product(axis, repeat=len(inputs))), dtype=float)
    return RBFNetwork(
        name, tuple(inputs), centres, np.asarray(lower, float), np.asarray(upper, float), width
    )


def same_network(a: RBFNetwork, b: RBFNetwork) -> bool:
    """Whether two networks give the same basis (inputs, centres, ranges, width).

    Parameters
    ----------
    a, b : RBFNetwork
        The two networks.
    """
    return (
        a.inputs == b.inputs
        and a.width == b.width
        and np.array_equal(a.centres, b.centres)
        and np.array_equal(a.lower, b.lower)
        and np.array_equal(a.upper, b.upper)
    )
