"""
The reinforcement-learning step of thesis Fig. 5.6, vectorised over agents.

One step for a batch of ``B`` agents::

    z' = z + dt u                       (latent action, learner coordinates)
    y' , var = model.decode(z')         (generative mapping -> commanded posture)
    y  = plant(y_prev, y')              (perfect tracking, or first-order tracking)
    x  = FK(y)                          (task space: end-effector positions)
    r  = R(x)                           (reward from the true state)
    z  = encode(y + sensor noise)       (out-of-sample mapping back to latent space)

Termination (penalty ``R0``, thesis 5.5): the end-effectors hit an obstacle; the
state leaves the learner's box or the posture leaves the joint limits (state-space
boundary); the constraint error exceeds the task tolerance (broken constraint); the
predictive variance of ``z'`` exceeds the threshold. Reasons are reported with the
codes of :data:`REASONS`.

Learner coordinates
-------------------
Latent learners work in *standardised* latent coordinates ``(z - mean) / std`` of
the model's training latent points (per dimension), so the thesis's action size
0.1 means the same for a GPLVM and a PCA latent space whatever their scale (the
thesis does not say how its latent spaces were scaled). The learner's box is the
range of the standardised training latents widened by ``margin`` (10 %) of that
range on every side. The full-space learner (``IdentityModel``) uses the robot's
state box and no scaling.

Tracking variants
-----------------
``'perfect'``: the plant reaches the decoded posture exactly; then the inverse of
the generative mapping is exact too (the thesis's simplifying assumption, L1304), so
``z = z'`` and no encoder is called (also the fast path). ``'first_order'``: the
driver's first-order response ``y <- y' + (y - y') exp(-dt / tau)`` (tau 0.05 s
default) with Gaussian sensor noise ``noise_std`` (rad or m, default 1e-3) on the
measurement, which the out-of-sample mapping ``encode(y_meas, encode_method)``
(``'gp'``; ``'ml'`` returns decoded postures exactly, see :class:`LatentEnv`) returns
to latent space; reward and termination use the true posture.

"""

import numpy as np

__all__ = ['LatentEnv', 'REASONS']

REASONS = {0: 'none', 1: 'obstacle', 2: 'boundary', 3: 'constraint', 4: 'variance'}


class _FastGPMean:
    """
    The GPLVM predictive mean (and, on request, variance) without per-call overhead.

    Built from a fitted :class:`latent_control.gplvm.GPLVM`'s prediction state and
    verified against ``model.decode`` on random points at construction; if anything
    differs (or the model is another kind) :func:`fast_decoder` returns None and the
    environment calls ``model.decode``. The variance is computed only when asked
    for (most tasks terminate on the constraint, not on the variance).
    """

    def __init__(self, model):
        p = model.kernel_
        self.Z = np.asarray(model.latent_, dtype=float)
        self.Zsq = np.einsum('ij,ij->i', self.Z, self.Z)
        self.coef = -0.5 / p.lengthscale ** 2
        self.variance = float(p.variance)
        self.bias = float(p.bias)
        self.alpha_y = np.asarray(model._alpha_y, dtype=float)
        self.offset = np.asarray(model.mean_, dtype=float)
        self.Kinv = np.asarray(model._Kinv, dtype=float)
        self.kss = float(model._kss)

    def __call__(self, Z, need_var=True):
        d2 = Z @ (-2.0 * self.Z.T)
        d2 += np.einsum('ij,ij->i', Z, Z)[:, None]
        d2 += self.Zsq
        np.maximum(d2, 0.0, out=d2)
        d2 *= self.coef
        ks = np.exp(d2, out=d2)
        ks *= self.variance
        ks += self.bias
        mean = ks @ self.alpha_y
        mean += self.offset
        if not need_var:
            return mean, None
        var = self.kss - np.einsum('ij,ij->i', ks @ self.Kinv, ks)
        return mean, np.maximum(var, 0.0)


def fast_decoder(model, rng=None):
    """
    Return a fast GPLVM decoder equal to ``model.decode``, or None.

    Parameters
    ----------
    model : object
        State model (decode / encode).
    rng : numpy.random.Generator, optional
        Random generator.

    Returns
    -------
    callable or None
        ``f(Z, need_var=True) -> (mean (M, D), var (M,) or None)``.

    """
    try:
        from latent_control.gplvm import GPLVM
    except ImportError:
        return None
    if type(model) is not GPLVM:
        return None
    try:
        f = _FastGPMean(model)
    except (AttributeError, TypeError, ValueError):
        return None
    rng = np.random.default_rng(0) if rng is None else rng
    Z = f.Z[rng.integers(0, f.Z.shape[0], 16)] + rng.standard_normal((16, f.Z.shape[1]))
    m0, v0 = model.decode(Z)
    m1, v1 = f(Z)
    if not (np.allclose(m0, m1, rtol=1e-8, atol=1e-9)
            and np.allclose(v0, v1, rtol=1e-6, atol=1e-6 * f.kss)):
        return None
    return f


def _encode(model, Y, method):
    try:
        return np.asarray(model.encode(Y, method=method), dtype=float)
    except TypeError:
        return np.asarray(model.encode(Y), dtype=float)


class LatentEnv:
    """
    A task seen through a state model (GPLVM, PCA or identity), batched over agents.

    Parameters
    ----------
    task : latent_control.rl.tasks.Task
        The task.
    model : object
        ``decode(Z) -> (mean (M, D), var (M,))``, ``encode(Y, method) -> (M, Q)``, and
        (latent models) ``latent_`` (N, Q) training latent points.
    tracking : {'perfect', 'first_order'}
        Tracking variant (see the module docstring).
    tau : float
        First-order tracking time constant, s.
    noise_std : float
        Sensor noise standard deviation (joint units).
    encode_method : str
        Out-of-sample mapping for ``encode`` (``'gp'``, ``'ml'``, ``'ll'``, ``'gp+ml'``).
        With first-order tracking every step is encoded, and the round trip
        ``encode(decode(z))`` should return the commanded point. Measured on
        ``bimanual_arms`` (a GPLVM, 200 random latent points): the round-trip error of
        ``'gp'`` has median 0.137 standardised latent units (nine latent steps), that
        of ``'ml'`` is below 1e-4; greedy policies trained with perfect tracking (4
        trials x 400 episodes) reached 86 % of 20 starts with perfect tracking, 84 %
        with first-order tracking through ``'ml'`` and 46 % (of 50) through ``'gp'``,
        whose bias stalled the runs about 0.11 m from the target (also with no sensor
        noise and tau 1e-4 s). ``'ml'`` costs 4.3 ms per call of 4 postures against
        0.02 ms, too slow for training (a 4 x 400 first-order run did not finish in
        10 minutes), so ``'gp'`` stays the default; evaluate first-order runs with
        ``'ml'``.
    margin : float
        Box widening as a fraction of the latent range.

    """

    def __init__(self, task, model, *, tracking='perfect', tau=0.05, noise_std=1e-3,
                 encode_method='gp', margin=0.1):
        if tracking not in ('perfect', 'first_order'):
            raise ValueError(f"tracking must be 'perfect' or 'first_order', got {tracking!r}")
        self.task = task
        self.model = model
        self.tracking = tracking
        self.tau = float(tau)
        self.noise_std = float(noise_std)
        self.encode_method = encode_method
        from latent_control.rl.models import IdentityModel
        self.is_full = isinstance(model, IdentityModel)
        if self.is_full:
            self.mean = np.zeros(model.dim)
            self.scale = np.ones(model.dim)
            lo = model.lower if model.lower is not None else task.robot.lower
            hi = model.upper if model.upper is not None else task.robot.upper
            self.lower, self.upper = np.asarray(lo, float), np.asarray(hi, float)
        else:
            Z = getattr(model, 'latent_', None)
            if Z is None:
                Z = _encode(model, task.Y, encode_method)
            Z = np.asarray(Z, dtype=float)
            self.mean = Z.mean(axis=0)
            self.scale = Z.std(axis=0) + 1e-12
            S = (Z - self.mean) / self.scale
            lo, hi = S.min(axis=0), S.max(axis=0)
            width = hi - lo
            self.lower, self.upper = lo - margin * width, hi + margin * width
        self.dim = self.lower.size
        self._fast = None if self.is_full else fast_decoder(model)
        if not self.is_full:
            # build (and cache) the out-of-sample mapping now, not first at evaluation
            self.encode(np.asarray(task.Y[:1], dtype=float))
        self._need_var = task.variance_threshold is not None

    # ------------------------------------------------------------ mappings
    def decode(self, S, need_var=True):
        """
        Decode learner coordinates to postures.

        Parameters
        ----------
        S : numpy.ndarray, shape (B, Q)
            Points in learner coordinates.
        need_var : bool
            False allows skipping the variance (then zeros are returned).

        Returns
        -------
        y : numpy.ndarray, shape (B, D)
        var : numpy.ndarray, shape (B,)

        """
        Z = S * self.scale + self.mean
        if self.is_full:
            return Z, np.zeros(Z.shape[0])
        if self._fast is not None:
            mean, var = self._fast(Z, need_var)
            return mean, (np.zeros(Z.shape[0]) if var is None else var)
        mean, var = self.model.decode(Z)
        return np.asarray(mean, dtype=float), np.asarray(var, dtype=float).reshape(-1)

    def encode(self, Y):
        """
        Encode postures to learner coordinates.

        Parameters
        ----------
        Y : numpy.ndarray, shape (B, D)
            Postures (joint units).

        Returns
        -------
        numpy.ndarray, shape (B, Q)

        """
        return (_encode(self.model, Y, self.encode_method) - self.mean) / self.scale

    # ------------------------------------------------------------- checks
    def evaluate(self, S, y, var):
        """
        Reward and termination of states.

        Parameters
        ----------
        S : numpy.ndarray, shape (B, Q)
            Learner coordinates (the commanded point ``z'``).
        y : numpy.ndarray, shape (B, D)
            True postures.
        var : numpy.ndarray, shape (B,)
            Predictive variance at ``S``.

        Returns
        -------
        reward : numpy.ndarray, shape (B,)
            Task reward (without the penalty).
        reason : numpy.ndarray of int, shape (B,)
            0 (continue) or the termination code of :data:`REASONS` (first that applies
            in the order obstacle, boundary, constraint, variance).
        x : numpy.ndarray, shape (B, T)
            Task-space states.
        cerr : numpy.ndarray, shape (B,)
            Constraint errors, m.

        """
        task = self.task
        eff = task.effectors(y)
        x = task.task_space(eff)
        reward = task.rewards(x)
        reason = np.zeros(S.shape[0], dtype=np.int64)
        cerr = task.constraint_error(y)
        if task.variance_threshold is not None:
            reason[var > task.variance_threshold] = 4
        if task.constraint_tol is not None:
            reason[cerr > task.constraint_tol] = 3
        out = (np.any(S < self.lower, axis=1) | np.any(S > self.upper, axis=1)
               | ~task.within_limits(y))
        reason[out] = 2
        reason[task.in_obstacle(eff)] = 1
        return reward, reason, x, cerr

    # --------------------------------------------------------------- step
    def step(self, S_cmd, y_prev, rng=None):
        """
        Execute the commanded latent points (Fig. 5.6).

        Parameters
        ----------
        S_cmd : numpy.ndarray, shape (B, Q)
            ``z + dt u`` in learner coordinates.
        y_prev : numpy.ndarray, shape (B, D)
            True plant postures before the step.
        rng : numpy.random.Generator, optional
            Sensor noise (``'first_order'``).

        Returns
        -------
        S : numpy.ndarray, shape (B, Q)
            Estimated next learner state.
        y : numpy.ndarray, shape (B, D)
            True postures after the step.
        reward : numpy.ndarray, shape (B,)
            Reward, with the termination penalty instead where terminated.
        reason : numpy.ndarray of int, shape (B,)
        x : numpy.ndarray, shape (B, T)
        cerr : numpy.ndarray, shape (B,)

        """
        y_cmd, var = self.decode(S_cmd, self._need_var)
        if self.tracking == 'perfect':
            y = y_cmd
        else:
            y = y_cmd + (y_prev - y_cmd) * np.exp(-self.task.dt / self.tau)
        reward, reason, x, cerr = self.evaluate(S_cmd, y, var)
        if self.tracking == 'perfect' or self.is_full and self.noise_std == 0.0:
            S = S_cmd
        else:
            if rng is None:
                raise ValueError('rng is required for first_order tracking')
            S = self.encode(y + self.noise_std * rng.standard_normal(y.shape))
        reward = np.where(reason > 0, self.task.penalty, reward)
        return S, y, reward, reason, x, cerr

    # -------------------------------------------------------------- starts
    def starts_from_postures(self, Y):
        """
        Map task-space start postures into the learner's space.

        Parameters
        ----------
        Y : numpy.ndarray, shape (B, D)
            Postures (joint units).

        Returns
        -------
        S : numpy.ndarray, shape (B, Q)
            Encoded start (clipped to the box).
        y : numpy.ndarray, shape (B, D)
            The plant posture the learner starts from (the decoded start with
            perfect tracking; the given posture otherwise).

        """
        S = np.clip(self.encode(Y), self.lower, self.upper)
        if self.tracking == 'perfect':
            return S, self.decode(S)[0]
        return S, np.asarray(Y, dtype=float).copy()

    def sample_starts(self, n, rng, max_rounds=50):
        """
        Draw training starts from the task's start distribution.

        Parameters
        ----------
        n : int
            Number of postures.
        rng : numpy.random.Generator
            Random generator.
        max_rounds : int
            Rejection rounds for ``'latent_uniform'`` (states already terminal are
            redrawn); after that, the remaining starts are accepted as they are.

        Returns
        -------
        S : numpy.ndarray, shape (n, Q)
        y : numpy.ndarray, shape (n, D)

        """
        if self.task.start == 'task_gaussian':
            return self.starts_from_postures(self.task.task_gaussian_starts(n, rng))
        S_out, y_out = [], []
        need = n
        for _ in range(max_rounds):
            S = self.lower + (self.upper - self.lower) * rng.random((2 * need, self.dim))
            y, var = self.decode(S)
            _, reason, _, _ = self.evaluate(S, y, var)
            ok = reason == 0
            S_out.append(S[ok][:need])
            y_out.append(y[ok][:need])
            need -= int(min(ok.sum(), need))
            if need == 0:
                break
        if need > 0:
            S_out.append(S[:need])
            y_out.append(y[:need])
        return np.concatenate(S_out), np.concatenate(y_out)
