"""Finite-difference gradient checks shared by the tests (not a test module)."""

import numpy as np


def central_diff(f, x, h=1e-6):
    """
    Central finite-difference gradient of a scalar function.

    Parameters
    ----------
    f : callable
        ``f(x) -> float``.
    x : numpy.ndarray, any shape
        Point of the derivative.
    h : float
        Step along each coordinate (units of ``x``).

    Returns
    -------
    numpy.ndarray, shape of ``x``
        ``(f(x + h e_k) - f(x - h e_k)) / (2 h)`` for every coordinate k.

    """
    g = np.zeros_like(x)
    for k in np.ndindex(x.shape):
        e = np.zeros_like(x)
        e[k] = h
        g[k] = (f(x + e) - f(x - e)) / (2 * h)
    return g


def assert_value_and_grad(value_and_grad, x, *, h=1e-6, rtol=1e-4, atol_fraction=1e-6):
    """
    Assert that an analytic gradient matches central finite differences.

    Parameters
    ----------
    value_and_grad : callable
        ``value_and_grad(x) -> (float, gradient of the shape of x)``, e.g. a latent
        prior's ``value_and_grad``.
    x : numpy.ndarray, any shape
        Point of the check.
    h : float
        Finite-difference step.
    rtol : float
        Relative tolerance of each entry.
    atol_fraction : float
        Absolute tolerance as a fraction of the largest gradient entry.

    Raises
    ------
    AssertionError
        If the gradients differ beyond the tolerances.

    """
    _, grad = value_and_grad(x)
    num = central_diff(lambda z: value_and_grad(z)[0], x, h=h)
    np.testing.assert_allclose(grad, num, rtol=rtol, atol=atol_fraction * np.abs(grad).max())
