"""Cantilever roots and mode shapes: machine precision, stable at high mode numbers."""

import numpy as np
import pytest

from avc_mj.physics.shapes import bending_shape, cantilever_root, cantilever_roots, torsion_shape

# Published roots of cos(x)cosh(x) = -1 (e.g. Blevins, Formulas for Natural Frequency and
# Mode Shape, Table 8-1, to 14 digits).
PUBLISHED = [1.87510406871196, 4.69409113297418, 7.85475743823761, 10.9955407348755]


def test_roots_match_published_values():
    lam = cantilever_roots(4)
    assert np.allclose(lam, PUBLISHED, rtol=0, atol=1e-13)


def test_roots_solve_the_equation_to_machine_precision():
    for n in range(1, 41):
        lam = cantilever_root(n)
        # cos(λ) + 1/cosh(λ) = 0 is the well-scaled form (slope ≈ 1 at the root): the
        # residual is the round-off of λ itself, a few ulp(λ)
        assert abs(np.cos(lam) + 1.0 / np.cosh(lam)) < 4 * np.spacing(lam)
        # and the root tends to (2n-1)π/2 with error ~2e^{-λ}
        assert abs(lam - (2 * n - 1) * np.pi / 2) < 3 * np.exp(-lam) + 2 * np.spacing(lam)


@pytest.mark.parametrize("nmax", [30])
def test_high_modes_stay_orthonormal(nmax):
    L = 16.0
    x, w = np.polynomial.legendre.leggauss(400)
    s, w = (x + 1) * L / 2, w * L / 2
    P = np.array([bending_shape(n, s, L) for n in range(1, nmax + 1)])
    G = (P * w) @ P.T / L
    assert np.abs(G - np.eye(nmax)).max() < 1e-12
    tips = [bending_shape(n, np.array([L]), L)[0] for n in range(1, nmax + 1)]
    assert np.allclose(tips, 2.0, atol=1e-12)
    assert np.all(np.isfinite(P))


def test_derivatives_match_finite_differences_at_mode_25():
    L, n = 2.0, 25
    s = np.linspace(0.1, 1.9, 7)
    h = 1e-6
    for d in range(3):
        fd = (bending_shape(n, s + h, L, d) - bending_shape(n, s - h, L, d)) / (2 * h)
        exact = bending_shape(n, s, L, d + 1)
        assert np.allclose(fd, exact, rtol=1e-5, atol=1e-5 * np.abs(exact).max())


def test_clamped_free_boundary_conditions():
    L = 3.0
    for n in (1, 2, 7, 20):
        assert abs(bending_shape(n, np.array([0.0]), L)[0]) < 1e-13
        assert abs(bending_shape(n, np.array([0.0]), L, 1)[0]) < 1e-12
        scale2 = (cantilever_root(n) / L) ** 2
        assert abs(bending_shape(n, np.array([L]), L, 2)[0]) < 1e-10 * scale2
        assert abs(bending_shape(n, np.array([L]), L, 3)[0]) < 1e-10 * scale2 * n / L
    assert abs(torsion_shape(3, np.array([0.0]), L)[0]) < 1e-15
    assert abs(torsion_shape(3, np.array([L]), L, 1)[0]) < 1e-14


def test_sign_conventions():
    L = 1.0
    s = np.array([0.0, L])
    for n in (1, 2, 3, 4):
        tip = bending_shape(n, s, L, 0, "tip_positive")[1]
        curv = bending_shape(n, s, L, 2, "root_curvature_positive")[0]
        assert tip > 0 and curv > 0
