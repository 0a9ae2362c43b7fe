"""
Template prior over latent sequences (TmP-GPLVM, thesis ch. 4.3, eq. 4.4-4.8).

Each of the S demonstrated sequences (all of length T) is modelled in latent space as
a translated copy of one template ``Zbar`` (T, Q) plus independent noise: for latent
dimension i and sequence s, ``z_si = Zbar[:, i] + b_si 1 + eps`` with ``b_si ~ N(0, 1)``
and ``eps ~ N(0, sigma_T^2 I)`` (the weight-space view of eq. 4.6-4.7 with A = I).
Integrating out the translation gives eq. 4.8, a Gaussian per sequence and dimension:

    z_si ~ N(Zbar[:, i], Khat),   Khat = 1 1^T + sigma_T^2 I   (T x T).

With Sherman-Morrison ``Khat^-1 = (I - 1 1^T / (T + sigma_T^2)) / sigma_T^2`` and
``log|Khat| = (T - 1) log sigma_T^2 + log(T + sigma_T^2)``, so value and gradient cost
O(N Q) and need no factorisation. The thesis fixed the template to a diagonal line
and ``sigma_T^2 = 1e-3`` (DLR arm, L1100) or ``1e-7`` (mocap, L1150); the optimisation
then only arranges the sequences, and it converges from random initialisation.

Protocol for :class:`latent_control.gplvm.GPLVM` (option ``template_prior``):
``TemplatePrior(sequences, latent_dim, **settings).value_and_grad(Z)`` returns the
negative log prior (float, nats, constants included) and its gradient (N, Q) w.r.t.
the latent points; the model adds both to its negative log-likelihood. The
translation prior ``b ~ N(0, 1)`` already keeps the sequences near the template, so
the model's own ``N(0, I)`` latent prior is optional on top of it (the sum is still a
proper prior). :meth:`TemplatePrior.initial_latent` gives a ``lines``-like layout
(translated copies of the template), useful as a warm start. Random (or PCA, ...)
starts work best after :meth:`TemplatePrior.project` (each sequence replaced by the
template translated to the sequence's mean): GPLVM, please apply ``project`` to the
initial latent points when a prior object has it (fits from raw random starts
sometimes end with a collapsed kernel lengthscale).

Choosing ``sigma2``: it sets how far a sequence may bend away from its translated
template copy, relative to the template's extent (``template_scale``). Measured on
this project's LWR position set (``lwr_position``, 20 poses per trajectory, width 1:
18 kept trajectories, fit as in ``latent-control-experiment dmp-interpolation``,
150 L-BFGS-B iterations): the thesis's DLR value 1e-3 left sequences up to 0.06-0.19
(latent units) off their template copies, so a DMP learnt on the first trajectory
and modulated to the others missed them by 1.4-2.6 cm in task space (lines, random
and PCA starts; 0 % success at the 3.2 mm criterion). From the ``lines`` start,
1e-5 (deviation 0.003) and 1e-7 (4e-4) gave 100 % successes at widths 1, 3 and 5
(median task RMSE 0.1-1.8 mm); random starts reached 88-94 % at width 1.
Use 1e-5 to 1e-7 for data as regular as these.

Sequences must have equal length; resample them first with
:func:`latent_control.resampling.resample_sequences`.
"""

from latent_control.latent_checks import check_latent_dim, check_matrix, check_positive
from latent_control.resampling import sequence_groups
import numpy as np

__all__ = ['TemplatePrior', 'diagonal_template']

_LOG_2PI = np.log(2.0 * np.pi)


def diagonal_template(length, latent_dim, *, scale=1.0):
    """
    Diagonal line template: every latent coordinate runs from -scale to +scale.

    Parameters
    ----------
    length : int
        Number of points T (>= 2).
    latent_dim : int
        Latent dimensionality Q (>= 1).
    scale : float
        Half extent of the line along each latent axis (latent units).

    Returns
    -------
    ndarray, shape (T, Q)
        ``Zbar[t, i] = scale * (2 t / (T - 1) - 1)`` for every i.

    """
    if int(length) != length or length < 2:
        raise ValueError(f'length must be an integer >= 2; got {length!r}')
    latent_dim = check_latent_dim(latent_dim)
    check_positive('scale', scale)
    line = scale * np.linspace(-1.0, 1.0, int(length))
    return np.repeat(line[:, None], latent_dim, axis=1)


class TemplatePrior:
    """
    Negative log template prior (eq. 4.8) on the latent points of S equal sequences.

    Parameters
    ----------
    sequences : array_like, shape (N,), int
        Sequence label of each latent point; rows of one sequence in time order.
        All S sequences must have the same length T (N = S T).
    latent_dim : int
        Latent dimensionality Q.
    template : array_like, shape (T, Q), optional
        The fixed template ``Zbar``; default :func:`diagonal_template` with
        ``template_scale``.
    sigma2 : float
        Template noise variance ``sigma_T^2`` (latent units squared), default 1e-3.
    template_scale : float
        Half extent of the default diagonal template, default 1.

    Attributes
    ----------
    labels : ndarray, shape (S,)
        Sequence labels in order of first appearance.
    index : ndarray, shape (S, T), int
        Row of Z of time step t of sequence s.
    template : ndarray, shape (T, Q)
    sigma2 : float

    Raises
    ------
    ValueError
        If ``sequences`` is missing or malformed, the sequences have unequal lengths
        (resample with :func:`latent_control.resampling.resample_sequences`), or
        ``template`` / ``sigma2`` are invalid.

    """

    def __init__(self, sequences, latent_dim, *, template=None, sigma2=1e-3,
                 template_scale=1.0):
        if sequences is None:
            raise ValueError('the template prior needs sequences: an (N,) array of integer '
                             'sequence labels, one per latent point')
        seq = np.asarray(sequences)
        if seq.ndim != 1:
            raise ValueError(f'sequences must have shape (N,); got {seq.shape}')
        self.labels, groups = sequence_groups(seq, seq.shape[0])
        lengths = np.array([g.size for g in groups])
        if np.any(lengths != lengths[0]):
            detail = dict(zip(self.labels.tolist(), lengths.tolist()))
            raise ValueError(
                'the template prior needs sequences of equal length; got lengths '
                f'{detail}. Resample them first with '
                'latent_control.resampling.resample_sequences(Y, sequences, length)')
        if lengths[0] < 2:
            raise ValueError('the template prior needs sequences of at least 2 points')
        self.latent_dim = check_latent_dim(latent_dim)
        self.sigma2 = check_positive('sigma2', sigma2)
        self.length = int(lengths[0])
        self.n_rows = seq.shape[0]
        self.index = np.stack(groups)
        if template is None:
            template = diagonal_template(self.length, self.latent_dim, scale=template_scale)
        self.template = check_matrix('template', template, (self.length, self.latent_dim),
                                     '(T, Q)', finite=True)

    @property
    def n_sequences(self):
        """Return the number of sequences S."""
        return self.index.shape[0]

    def _residuals(self, Z):
        Z = check_matrix('Z', Z, (self.n_rows, self.latent_dim))
        return Z[self.index] - self.template[None]            # (S, T, Q)

    def value_and_grad(self, Z):
        """
        Negative log prior and its gradient.

        Parameters
        ----------
        Z : array_like, shape (N, Q)
            Latent points (rows as in ``sequences``).

        Returns
        -------
        value : float
            ``-log P(Z | Zbar)`` of eq. 4.8, constants included (nats).
        grad : ndarray, shape (N, Q)
            Its gradient w.r.t. Z, ``Khat^-1 (z_si - Zbar_i)`` per sequence and dim.

        """
        R = self._residuals(Z)
        s2, T = self.sigma2, self.length
        col = R.sum(axis=1, keepdims=True)                     # (S, 1, Q)
        KinvR = (R - col / (T + s2)) / s2
        quad = np.sum(R * KinvR)
        logdet = (T - 1) * np.log(s2) + np.log(T + s2)
        const = 0.5 * self.n_sequences * self.latent_dim * (T * _LOG_2PI + logdet)
        grad = np.empty((self.n_rows, self.latent_dim))
        grad[self.index] = KinvR
        return 0.5 * quad + const, grad

    def translations(self, Z):
        """
        Posterior mean translation of each sequence against the template.

        Parameters
        ----------
        Z : array_like, shape (N, Q)
            Latent points.

        Returns
        -------
        ndarray, shape (S, Q)
            ``E[b_s | z_s] = sum_t (z_st - Zbar_t) / (T + sigma_T^2)``.

        """
        R = self._residuals(Z)
        return R.sum(axis=1) / (self.length + self.sigma2)

    def deviation(self, Z):
        """
        RMS distance of each sequence from its best translated copy of the template.

        Parameters
        ----------
        Z : array_like, shape (N, Q)
            Latent points.

        Returns
        -------
        ndarray, shape (S,)
            Root mean squared residual after removing each sequence's mean offset
            (latent units); zero for exact translated copies.

        """
        R = self._residuals(Z)
        R = R - R.mean(axis=1, keepdims=True)
        return np.sqrt(np.mean(np.sum(R ** 2, axis=2), axis=1))

    def project(self, Z):
        """
        Nearest translated copies of the template (the prior's mode for given means).

        Every sequence is replaced by the template shifted to the sequence's mean
        offset, ``z_st -> Zbar_t + mean_t'(z_st' - Zbar_t')``. Applied to an initial
        latent layout (random, PCA, ...) before fitting it removes the shape residual
        that the prior would otherwise pull in with gradients of size
        ``1 / sigma_T^2``; in tests this turned random starts from about 5 of 8 good
        TmP-GPLVM fits (the rest with a collapsed lengthscale) into 8 of 8.

        Parameters
        ----------
        Z : array_like, shape (N, Q)
            Latent points.

        Returns
        -------
        ndarray, shape (N, Q)
            Exact translated copies (``deviation`` 0), same per-sequence means as Z.

        """
        R = self._residuals(Z)
        out = np.empty((self.n_rows, self.latent_dim))
        out[self.index] = self.template[None] + R.mean(axis=1, keepdims=True)
        return out

    def initial_latent(self, *, spread=1.0, rng=None, jitter=0.0):
        """
        Latent layout of translated template copies, one per sequence.

        The copies are offset along a direction orthogonal to the template's main
        direction (first to last point), evenly in ``[-spread, spread]`` in the order
        of the labels; for Q = 1 the offsets lie along the only axis.

        Parameters
        ----------
        spread : float
            Half range of the offsets (latent units).
        rng : numpy.random.Generator, optional
            Source of the optional jitter.
        jitter : float
            Std of Gaussian noise added to every point (latent units), default 0.

        Returns
        -------
        ndarray, shape (N, Q)

        """
        Q, S = self.latent_dim, self.n_sequences
        main = self.template[-1] - self.template[0]
        if Q == 1:
            direction = np.ones(1)
        else:
            norm = np.linalg.norm(main)
            main = main / norm if norm > 0 else np.eye(Q)[0]
            # the basis vector least aligned with the main direction, orthogonalised
            e = np.eye(Q)[np.argmin(np.abs(main))]
            direction = e - main * (e @ main)
            direction /= np.linalg.norm(direction)
        offsets = np.linspace(-spread, spread, S) if S > 1 else np.zeros(1)
        Z = np.empty((self.n_rows, Q))
        Z[self.index] = self.template[None] + offsets[:, None, None] * direction
        if jitter > 0:
            if rng is None:
                raise ValueError('rng (numpy.random.Generator) is required when jitter > 0')
            Z = Z + jitter * rng.standard_normal(Z.shape)
        return Z
