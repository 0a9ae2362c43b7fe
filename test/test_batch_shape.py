"""Tests of latent_control.batch_shape (the (d,) / (M, d) point check)."""

from latent_control.batch_shape import as_batch
import numpy as np
import pytest


def test_single_point_becomes_batch_of_one():
    Z = as_batch([1, 2], 2)
    assert Z.shape == (1, 2) and Z.dtype == float
    assert np.array_equal(as_batch(np.ones((3, 2)), 2), np.ones((3, 2)))


def test_wrong_shape_names_argument_and_dim():
    with pytest.raises(ValueError, match=r'^Z must have shape \(Q,\) or \(M, Q\) with Q = 2, '
                                         r'got \(1, 3\)$'):
        as_batch(np.zeros(3), 2)
    with pytest.raises(ValueError, match=r'Yn must have shape \(D,\) or \(M, D\) with D = 4'):
        as_batch(np.zeros((1, 1, 4)), 4, name='Yn', dim_name='D')


def test_finite_only_when_asked():
    assert np.isnan(as_batch([np.nan, 0.0], 2)).any()
    with pytest.raises(ValueError, match='Z must be finite'):
        as_batch([np.nan, 0.0], 2, finite=True)
