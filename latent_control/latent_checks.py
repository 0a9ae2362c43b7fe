"""
Argument checks shared by the latent-space priors and maps of the GPLVM variants.

The template prior (:mod:`latent_control.template_prior`), the GPDM dynamics prior
(:mod:`latent_control.gpdm`) and the back-constraints
(:mod:`latent_control.back_constraints`) take the same kinds of arguments: a latent
dimensionality Q, positive settings (variances, lengthscales) and (N, Q) arrays of
latent points or their gradients. These functions check them and raise
``ValueError`` naming the argument and the expected value or shape.
"""

import numpy as np

__all__ = ['check_latent_dim', 'check_matrix', 'check_positive']


def check_latent_dim(latent_dim):
    """
    Check a latent dimensionality.

    Parameters
    ----------
    latent_dim : int or integral float
        Latent dimensionality Q.

    Returns
    -------
    int
        Q.

    Raises
    ------
    ValueError
        If ``latent_dim`` is not an integer >= 1.

    """
    if int(latent_dim) != latent_dim or latent_dim < 1:
        raise ValueError(f'latent_dim must be an integer >= 1; got {latent_dim!r}')
    return int(latent_dim)


def check_positive(name, value, *, strict=True):
    """
    Check a finite positive (or non-negative) setting.

    Parameters
    ----------
    name : str
        Argument name for the error message.
    value : float
        The setting (a variance, lengthscale, ridge, ...).
    strict : bool
        Require ``value > 0`` (default); else ``value >= 0``.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        If ``value`` is not finite, negative, or zero while ``strict``.

    """
    if not np.isfinite(value) or value < 0 or (strict and value == 0):
        kind = 'positive' if strict else 'non-negative'
        raise ValueError(f'{name} must be a {kind} finite float; got {value!r}')
    return float(value)


def check_matrix(name, value, shape, symbols='(N, Q)', *, finite=False):
    """
    Check a 2-D array of a known shape, e.g. latent points (N, Q).

    Parameters
    ----------
    name : str
        Argument name for the error message.
    value : array_like
        The array.
    shape : tuple of 2 int
        Required shape, e.g. ``(N, Q)``.
    symbols : str
        How the shape is written in the error message, default ``'(N, Q)'``.
    finite : bool
        Also require finite entries (default False).

    Returns
    -------
    numpy.ndarray, shape ``shape``
        ``value`` as a float array.

    Raises
    ------
    ValueError
        If the shape differs (message ``"{name} must have shape {symbols} = shape"``),
        or an entry is not finite while ``finite``.

    """
    value = np.asarray(value, dtype=float)
    if value.shape != tuple(shape):
        raise ValueError(f'{name} must have shape {symbols} = ({shape[0]}, {shape[1]}); '
                         f'got {value.shape}')
    if finite and not np.all(np.isfinite(value)):
        raise ValueError(f'{name} must be finite')
    return value
