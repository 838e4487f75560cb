"""Chebyshev-Lobatto collocation: nodes, differentiation matrices and barycentric
interpolation (the spatial discretisation of :mod:`hybrid.solutions.standing_wave`)."""
from __future__ import annotations

import math

import numpy as np
import scipy.linalg

__all__ = ["chebyshev_differentiation"]


def chebyshev_differentiation(n_points: int, max_order: int) -> tuple[np.ndarray, list[np.ndarray]]:
    """Chebyshev-Lobatto nodes ``x_j = cos(j pi / (n_points - 1))`` on [-1, 1] (descending)
    and the differentiation matrices of orders 1..max_order.

    Welfert's recursion as in Weideman & Reddy (ACM TOMS 26, 2000), with the trigonometric
    node differences and the negative-sum diagonal that keep higher orders accurate.
    """
    if n_points < 3:
        raise ValueError(f"n_points must be >= 3, got {n_points}")
    n = n_points
    j = np.arange(n)
    theta = j * math.pi / (n - 1)
    nodes = np.sin(math.pi * (n - 1 - 2 * j) / (2 * (n - 1)))
    half = np.tile(theta / 2.0, (n, 1)).T
    differences = 2.0 * np.sin(half.T + half) * np.sin(half.T - half)
    top = n // 2
    bottom = (n + 1) // 2
    differences = np.vstack([differences[:top], -np.flipud(np.fliplr(differences[:bottom]))])
    np.fill_diagonal(differences, 1.0)
    signs = scipy.linalg.toeplitz((-1.0) ** j)
    signs[0, :] *= 2.0
    signs[-1, :] *= 2.0
    signs[:, 0] /= 2.0
    signs[:, -1] /= 2.0
    inverse = 1.0 / differences
    np.fill_diagonal(inverse, 0.0)
    matrix = np.eye(n)
    matrices = []
    for order in range(1, max_order + 1):
        matrix = order * inverse * (signs * np.diag(matrix)[:, None] - matrix)
        np.fill_diagonal(matrix, 0.0)
        np.fill_diagonal(matrix, -matrix.sum(axis=1))
        matrices.append(matrix.copy())
    return nodes, matrices


def _lobatto_barycentric_weights(n_points: int) -> np.ndarray:
    weights = (-1.0) ** np.arange(n_points)
    weights[0] *= 0.5
    weights[-1] *= 0.5
    return weights


def _interpolation_matrix(nodes: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Barycentric interpolation from the Chebyshev-Lobatto nodes to ``targets`` (rows)."""
    weights = _lobatto_barycentric_weights(nodes.size)
    differences = targets[:, None] - nodes[None, :]
    exact = differences == 0.0
    differences[exact] = 1.0
    matrix = weights / differences
    matrix /= matrix.sum(axis=1, keepdims=True)
    hit_rows = np.nonzero(exact.any(axis=1))[0]
    matrix[hit_rows] = exact[hit_rows].astype(float)
    return matrix
