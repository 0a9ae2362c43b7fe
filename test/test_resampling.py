"""Tests of latent_control.resampling."""

from latent_control.resampling import resample_sequences, sequence_groups
import numpy as np
import pytest


def _curve(t):
    """Smooth 3-D curve of normalised time t (T,) -> (T, 3)."""
    return np.stack([np.sin(2.0 * t), t ** 3 - t, np.cos(3.0 * t)], axis=1)


def test_sequence_groups_order_and_time_order():
    seq = np.array([5, 5, 2, 5, 2, 7])
    labels, groups = sequence_groups(seq, 6)
    assert labels.tolist() == [5, 2, 7]
    assert [g.tolist() for g in groups] == [[0, 1, 3], [2, 4], [5]]


def test_sequence_groups_accepts_integral_floats():
    labels, groups = sequence_groups(np.array([0.0, 0.0, 1.0]), 3)
    assert labels.tolist() == [0, 1]


@pytest.mark.parametrize('bad, n, match', [
    (None, 3, 'sequences is required'),
    (np.zeros(4, int), 3, r'shape \(3,\)'),
    (np.zeros((3, 1), int), 3, r'shape \(3,\)'),
    (np.array([0.0, 0.5, 1.0]), 3, 'integer'),
])
def test_sequence_groups_input_checks(bad, n, match):
    with pytest.raises(ValueError, match=match):
        sequence_groups(bad, n)


def test_resample_reproduces_smooth_curve_and_endpoints():
    lengths = [27, 33, 37]
    Y = np.concatenate([_curve(np.linspace(0, 1, T)) + k for k, T in enumerate(lengths)])
    seq = np.repeat([10, 11, 12], lengths)
    Y_new, seq_new = resample_sequences(Y, seq)
    assert Y_new.shape == (3 * 33, 3)                       # median length, thesis L162
    assert seq_new.tolist() == [10] * 33 + [11] * 33 + [12] * 33
    t = np.linspace(0, 1, 33)
    for k in range(3):
        block = Y_new[33 * k:33 * (k + 1)]
        np.testing.assert_allclose(block, _curve(t) + k, atol=1e-4)
    # the 33-row sequence is unchanged; start and end postures kept exactly
    np.testing.assert_array_equal(Y_new[33:66], Y[27:60])
    np.testing.assert_allclose(Y_new[0], Y[0], atol=1e-12)
    np.testing.assert_allclose(Y_new[-1], Y[-1], atol=1e-12)


def test_resample_interleaved_rows_and_explicit_length():
    t1, t2 = np.linspace(0, 1, 10), np.linspace(0, 1, 14)
    Y1, Y2 = _curve(t1), _curve(t2) * 2.0
    # interleave the two sequences' rows, preserving time order within each
    Y = np.concatenate([Y1[:5], Y2[:7], Y1[5:], Y2[7:]])
    seq = np.array([0] * 5 + [1] * 7 + [0] * 5 + [1] * 7)
    Y_new, seq_new = resample_sequences(Y, seq, length=50)
    assert Y_new.shape == (100, 3)
    t = np.linspace(0, 1, 50)
    np.testing.assert_allclose(Y_new[:50], _curve(t), atol=2e-3)
    np.testing.assert_allclose(Y_new[50:], 2.0 * _curve(t), atol=2e-3)
    assert np.all(seq_new[:50] == 0) and np.all(seq_new[50:] == 1)


def test_resample_two_point_sequence_is_linear():
    Y = np.array([[0.0, 1.0], [2.0, -1.0], [5.0, 5.0], [5.0, 5.0], [5.0, 5.0]])
    seq = np.array([0, 0, 1, 1, 1])
    Y_new, _ = resample_sequences(Y, seq, length=5)
    np.testing.assert_allclose(Y_new[:5, 0], np.linspace(0, 2, 5), atol=1e-12)
    np.testing.assert_allclose(Y_new[:5, 1], np.linspace(1, -1, 5), atol=1e-12)


@pytest.mark.parametrize('Y, seq, length, match', [
    (np.zeros(4), np.zeros(4, int), None, r'shape \(N, D\)'),
    (np.full((4, 2), np.nan), np.zeros(4, int), None, 'finite'),
    (np.zeros((4, 2)), np.array([0, 0, 0, 1]), None, 'at least 2 rows'),
    (np.zeros((4, 2)), np.zeros(4, int), 1, 'length must be'),
    (np.zeros((4, 2)), np.zeros(4, int), 2.5, 'length must be'),
    (np.zeros((4, 2)), None, None, 'sequences is required'),
])
def test_resample_input_checks(Y, seq, length, match):
    with pytest.raises(ValueError, match=match):
        resample_sequences(Y, seq, length)
