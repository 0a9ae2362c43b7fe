"""Tests of latent_control.latent_checks (argument checks of the latent priors and maps)."""

from latent_control.latent_checks import check_latent_dim, check_matrix, check_positive
import numpy as np
import pytest


def test_latent_dim():
    assert check_latent_dim(3) == 3 and isinstance(check_latent_dim(2.0), int)
    for bad in (0, -1, 1.5):
        with pytest.raises(ValueError, match='latent_dim must be an integer >= 1'):
            check_latent_dim(bad)


def test_positive_strict_and_non_negative():
    assert check_positive('noise', 2) == 2.0 and isinstance(check_positive('noise', 2), float)
    assert check_positive('ridge', 0.0, strict=False) == 0.0
    with pytest.raises(ValueError, match='noise must be a positive finite float; got 0.0'):
        check_positive('noise', 0.0)
    for bad in (-1e-9, np.inf, np.nan):
        with pytest.raises(ValueError, match='ridge must be a non-negative finite float'):
            check_positive('ridge', bad, strict=False)


def test_matrix_shape_and_finiteness():
    Z = check_matrix('Z', [[1, 2], [3, 4], [5, 6]], (3, 2))
    assert Z.dtype == float and Z.shape == (3, 2)
    with pytest.raises(ValueError, match=r'^Z must have shape \(N, Q\) = \(3, 2\); got \(2, 3\)$'):
        check_matrix('Z', np.zeros((2, 3)), (3, 2))
    with pytest.raises(ValueError, match=r'template must have shape \(T, Q\) = \(3, 2\)'):
        check_matrix('template', np.zeros(6), (3, 2), '(T, Q)')
    Z[1, 0] = np.nan
    check_matrix('Z', Z, (3, 2))                            # finiteness is opt-in
    with pytest.raises(ValueError, match='Z0 must be finite'):
        check_matrix('Z0', Z, (3, 2), finite=True)
