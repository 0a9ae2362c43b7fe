"""
Discrete dynamic movement primitive (DMP) of thesis eq. 4.1-4.3.

One transformation system per dimension (joint or latent dimension), all driven by
one canonical system and vectorised over the dimensions::

    (1/tau) v'  = a_v (b_v (g - y) - v) + (g - y0) / (g* - y0*) f(xi)
    (1/tau) y'  = v
    (1/tau) xi' = -a_xi xi,     xi(0) = 1
    f(xi) = xi sum_i psi_i(xi) w_i / sum_i psi_i(xi),  psi_i = exp(-h_i (xi - c_i)^2)

Defaults are the thesis settings (L993): 40 basis functions, ``a_v = 25``,
``b_v = 25/4`` (critically damped), ``a_xi = 25/3``. Time is normalised by the
duration ``D`` of the demonstration: the DMP clock is ``s = tau t / D``, so
``tau = 1`` replays the demonstration at its own speed, ``tau = 2`` twice as fast.
The basis centres are equally spaced over the normalised duration ``s in [0, 1]``,
i.e. ``c_i = exp(-a_xi s_i)`` (all in ``[0, 1]``); equal spacing in the phase itself
leaves the second half of the movement to one or two basis functions. Widths are
chosen so that neighbouring basis functions overlap at ``overlap`` (0.5).

Integration is exact for the linear part: over a step ``h`` of the DMP clock the
state ``x = [y - g, v]`` evolves as ``x <- Phi(h) x + Gamma(h) u`` with the closed
form transition ``Phi(h) = expm(A h)`` of the 2x2 system and the forcing ``u`` held at
its value at the middle of the step (error O(h^2) in the forcing only); steps longer
than half the basis spacing are split into equal substeps. An open-loop rollout is
therefore a closed-form free response plus a convolution of the forcing with the
impulse response, with no per-step Python loop.

Learning: the demonstration is interpolated by a cubic spline (start velocity from
the first two samples) and the target forcing is regressed on the basis on at least
5 points per basis function, so short demonstrations (20 samples for 40 basis
functions) are reproduced as exactly as long ones.

Start velocity: ``y0'`` is taken from the first two samples of the demonstration
and kept fixed (thesis footnote 1 of ch. 4, in units of the DMP clock).

Degenerate ``g* - y0*`` (L994-1003): when the demonstration's start-goal difference
is tiny in some dimension, the scale ``(g - y0)/(g* - y0*)`` explodes. With
``rotate='auto'`` the DMP then works in a rotated frame in which every component of
``g* - y0*`` has the same magnitude ``|g* - y0*| / sqrt(Q)``; an isotropic GPLVM
kernel makes such a rotation of a latent space free. Inputs and outputs are always in
the caller's coordinates. A dimension whose ``g* - y0*`` is still zero (``Q = 1``, or
start equal to goal) uses the fixed scale 1 instead; there is no division by zero.
"""

import math

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.linalg import cho_factor, cho_solve
from scipy.signal import fftconvolve

__all__ = ['DMP', 'transition', 'transition_arrays', 'basis_centres_widths']

_FIT_MAPS = {}  # (sample-time grid, settings) -> weights map, shared by all instances
_SEEN_GRIDS = set()  # grids fitted once (the map is built on the second fit)


def basis_centres_widths(n_basis, a_xi, overlap=0.5):
    """
    Return the phase centres and widths of the basis functions.

    Parameters
    ----------
    n_basis : int
        Number of basis functions (>= 2).
    a_xi : float
        Canonical system constant.
    overlap : float
        Value of basis ``i`` at the centre of basis ``i + 1``, in (0, 1).

    Returns
    -------
    centres : ndarray, shape (n_basis,)
        ``c_i = exp(-a_xi i / (n_basis - 1))``, decreasing from 1.
    widths : ndarray, shape (n_basis,)
        ``h_i = -log(overlap) / (c_{i+1} - c_i)^2`` (the last repeats the one before).

    """
    centres = np.exp(-a_xi * np.linspace(0.0, 1.0, n_basis))
    gaps = np.abs(np.diff(centres))
    widths = -math.log(overlap) / gaps ** 2
    return centres, np.append(widths, widths[-1])


def _transition(h, a_v, b_v, lib):
    """
    Closed-form transition of one transformation system, with ``lib`` maths.

    Parameters
    ----------
    h : float or ndarray, shape (M,)
        Step(s) of the DMP clock (dimensionless, >= 0).
    a_v, b_v : float
        Transformation system constants.
    lib : module
        :mod:`math` for a float ``h``, :mod:`numpy` for an array (``cosh``,
        ``sinh``, ``cos``, ``sin`` and ``exp`` are taken from it).

    Returns
    -------
    tuple of float or of ndarray, each shape (M,)
        ``(p00, p01, p10, p11, g0, g1)``.

    """
    k = a_v * b_v
    mu = 0.5 * a_v
    d2 = mu * mu - k
    if d2 > 1e-12:
        d = math.sqrt(d2)
        c, s = lib.cosh(d * h), lib.sinh(d * h) / d
    elif d2 < -1e-12:
        w = math.sqrt(-d2)
        c, s = lib.cos(w * h), lib.sin(w * h) / w
    else:
        c, s = 1.0 + 0.5 * d2 * h * h, h * (1.0 + d2 * h * h / 6.0)
    e = lib.exp(-mu * h)
    p00, p01 = e * (c + mu * s), e * s
    p10, p11 = -e * s * k, e * (c - mu * s)
    return p00, p01, p10, p11, (1.0 - p11 - a_v * p01) / k, p01


def transition(h, a_v, b_v):
    """
    Exact discrete transition of one transformation system over ``h`` (plain floats).

    The system ``e' = v, v' = -a_v b_v e - a_v v + u`` (``e = y - g``, ``'`` = d/ds)
    with ``u`` constant over the step gives ``e1 = p00 e + p01 v + g0 u`` and
    ``v1 = p10 e + p11 v + g1 u``.

    Parameters
    ----------
    h : float
        Step of the DMP clock (dimensionless, >= 0).
    a_v, b_v : float
        Transformation system constants.

    Returns
    -------
    tuple of float
        ``(p00, p01, p10, p11, g0, g1)``.

    """
    return _transition(h, a_v, b_v, math)


def transition_arrays(h, a_v, b_v):
    """
    Vectorised :func:`transition` for an array of steps.

    Parameters
    ----------
    h : ndarray, shape (M,)
        Steps of the DMP clock (>= 0).
    a_v, b_v : float
        Transformation system constants.

    Returns
    -------
    tuple of ndarray, each shape (M,)
        ``(p00, p01, p10, p11, g0, g1)``.

    """
    return _transition(np.asarray(h, dtype=float), a_v, b_v, np)


def _equalising_rotation(d):
    """Return a rotation R (Q, Q) with all components of R d of magnitude |d|/sqrt(Q)."""
    q = d.size
    unit = d / np.linalg.norm(d)
    target = np.full(q, 1.0 / math.sqrt(q))
    u = unit - target
    if np.linalg.norm(u) < 1e-12:
        return np.eye(q)
    house = np.eye(q) - 2.0 * np.outer(u, u) / (u @ u)
    house[0] *= -1.0  # reflection -> proper rotation (det +1)
    return house


class DMP:
    """
    Discrete DMP over ``Q`` dimensions (eq. 4.1-4.3), learnt from one demonstration.

    Parameters
    ----------
    n_basis : int
        Number of basis functions per dimension (thesis: 40).
    a_v, b_v, a_xi : float
        Transformation and canonical system constants (thesis: 25, 25/4, 25/3).
    overlap : float
        Value of a basis function at its neighbour's centre, in (0, 1).
    rotate : {'auto', True, False}
        Degenerate-goal guard. ``'auto'`` rotates the working frame when the smallest
        component of ``g* - y0*`` is below ``rotate_tol`` times the average component
        magnitude ``|g* - y0*| / sqrt(Q)``; ``True`` always rotates, ``False`` never.
    rotate_tol : float
        Threshold of the ``'auto'`` guard.
    reg : float
        Ridge regularisation of the weight regression, relative to the mean diagonal
        of the basis Gram matrix.
    fit_points_per_basis : int
        The forcing target is sampled on at least this many points per basis function.
    substeps_per_basis : int
        Integration steps are at most ``1 / (substeps_per_basis (n_basis - 1))`` of the
        movement (longer output steps are split into equal substeps), so that the
        midpoint forcing resolves every basis function.

    Attributes
    ----------
    weights_ : ndarray, shape (n_basis, Q)
        Forcing-term weights in the working frame.
    rotation_ : ndarray, shape (Q, Q)
        Working frame ``y_w = rotation_ @ y`` (identity if not rotated).
    y0_, goal_ : ndarray, shape (Q,)
        Start ``y0*`` and goal ``g*`` of the demonstration.
    v0_ : ndarray, shape (Q,)
        Start velocity of the demonstration, per second at ``tau = 1``.
    duration_ : float
        Duration of the demonstration in seconds.
    dt_ : float
        Mean sample interval of the demonstration in seconds.
    n_samples_ : int
        Number of samples of the demonstration.

    """

    def __init__(self, n_basis=40, *, a_v=25.0, b_v=25.0 / 4.0, a_xi=25.0 / 3.0,
                 overlap=0.5, rotate='auto', rotate_tol=0.2, reg=1e-10,
                 fit_points_per_basis=5, substeps_per_basis=2):
        if not isinstance(n_basis, (int, np.integer)) or n_basis < 2:
            raise ValueError(f'n_basis must be an int >= 2, got {n_basis!r}')
        for name, val in (('a_v', a_v), ('b_v', b_v), ('a_xi', a_xi)):
            if not (np.isfinite(val) and val > 0):
                raise ValueError(f'{name} must be a finite float > 0, got {val!r}')
        if not 0.0 < overlap < 1.0:
            raise ValueError(f'overlap must be in (0, 1), got {overlap!r}')
        if rotate not in ('auto', True, False):
            raise ValueError(f"rotate must be 'auto', True or False, got {rotate!r}")
        if not rotate_tol >= 0.0:
            raise ValueError(f'rotate_tol must be >= 0, got {rotate_tol!r}')
        if not reg >= 0.0:
            raise ValueError(f'reg must be >= 0, got {reg!r}')
        for name, val in (('fit_points_per_basis', fit_points_per_basis),
                          ('substeps_per_basis', substeps_per_basis)):
            if not isinstance(val, (int, np.integer)) or val < 1:
                raise ValueError(f'{name} must be an int >= 1, got {val!r}')
        self.fit_points_per_basis = int(fit_points_per_basis)
        self.substeps_per_basis = int(substeps_per_basis)

        self.n_basis = int(n_basis)
        self.a_v, self.b_v, self.a_xi = float(a_v), float(b_v), float(a_xi)
        self.overlap = float(overlap)
        self.rotate = rotate
        self.rotate_tol = float(rotate_tol)
        self.reg = float(reg)
        # longest integration step of the DMP clock: a fraction of the basis spacing
        self._h_max = 1.0 / ((self.n_basis - 1) * self.substeps_per_basis)
        self.centres, self.widths = basis_centres_widths(self.n_basis, self.a_xi,
                                                         self.overlap)
        self._fitted = False
        self._running = False
        self._last_dt = None

    # ------------------------------------------------------------------ basis
    def forcing_basis(self, s):
        """
        Return the phase-weighted normalised basis ``xi psi_i / sum psi`` at clock ``s``.

        Parameters
        ----------
        s : ndarray, shape (M,)
            DMP clock (normalised time, 0 at the start, 1 at the demonstrated end).

        Returns
        -------
        ndarray, shape (M, n_basis)

        """
        xi = np.exp(-self.a_xi * np.asarray(s, dtype=float))
        logpsi = -self.widths * (xi[:, None] - self.centres) ** 2
        logpsi -= logpsi.max(axis=1, keepdims=True)  # no 0/0 far from all centres
        psi = np.exp(logpsi)
        return psi * (xi / psi.sum(axis=1))[:, None]

    # -------------------------------------------------------------------- fit
    def fit(self, t, Y):
        """
        Learn the forcing-term weights from one demonstration.

        The demonstration is interpolated by a cubic spline whose start velocity is
        the one from the first two samples (thesis footnote 1 of ch. 4; not-a-knot at
        the end). On ``max(T, fit_points_per_basis n_basis)`` points of it the target
        forcing ``f = y'' - a_v (b_v (g* - y) - y')`` (derivatives of the spline w.r.t.
        the DMP clock) is regressed on the basis by (ridge) linear least squares, so
        that the forcing is determined everywhere even for short demonstrations
        (T < n_basis).

        Parameters
        ----------
        t : ndarray, shape (T,)
            Strictly increasing sample times in seconds, T >= 3.
        Y : ndarray, shape (T, Q)
            Demonstrated trajectory.

        Returns
        -------
        DMP
            self.

        """
        t = np.asarray(t, dtype=float)
        Y = np.asarray(Y, dtype=float)
        if t.ndim != 1 or t.size < 3:
            raise ValueError(f't must have shape (T,) with T >= 3, got {t.shape}')
        if Y.ndim != 2 or Y.shape[0] != t.size or Y.shape[1] < 1:
            raise ValueError(f'Y must have shape (T, Q) = ({t.size}, Q), got {Y.shape}')
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(Y))):
            raise ValueError('t and Y must be finite')
        if not np.all(np.diff(t) > 0):
            raise ValueError('t must be strictly increasing')
        q = Y.shape[1]
        duration = t[-1] - t[0]
        s = (t - t[0]) / duration
        y0, goal = Y[0].copy(), Y[-1].copy()
        d = goal - y0
        norm = np.linalg.norm(d)
        rot = np.eye(q)
        if q > 1 and norm > 0 and self.rotate is not False:
            if self.rotate is True or np.min(np.abs(d)) < self.rotate_tol * norm / math.sqrt(q):
                rot = _equalising_rotation(d)
        Yw = Y @ rot.T
        v0w = (Yw[1] - Yw[0]) / s[1]
        self.weights_ = self._weights(s, Yw)
        gw = Yw[-1]
        self.rotation_ = rot
        self.y0_, self.goal_ = y0, goal
        self.v0_ = (Y[1] - Y[0]) / (t[1] - t[0])
        self._v0w = v0w
        dw = gw - Yw[0]
        # dimensions whose g* - y0* vanishes (relative to the movement) get scale 1
        extent = max(float(np.ptp(Yw, axis=0).max()), 1e-300)
        self._denom = np.where(np.abs(dw) > 1e-9 * extent, dw, np.inf)
        self.duration_ = float(duration)
        self.dt_ = float(duration / (t.size - 1))
        self.n_samples_ = int(t.size)
        self._quad = np.vstack([-self.widths, 2.0 * self.widths * self.centres,
                                -self.widths * self.centres ** 2])
        self._fitted = True
        self._running = False
        return self

    def _weights(self, s, Yw):
        """
        Regress the forcing weights (n_basis, Q) on the samples Yw (T, Q) at clock s.

        The spline, its derivatives, the target forcing and the ridge regression are
        all linear in the samples (the start velocity too), so ``weights = L @ Yw``
        with L (n_basis, T) depending only on ``s`` and the settings. The first fit on
        a grid regresses Yw directly; from the second fit on the same grid L is built
        once and cached (the last 32 grids, shared by all instances).
        """
        key = (s.tobytes(), self.n_basis, self.a_v, self.b_v, self.a_xi, self.overlap,
               self.reg, self.fit_points_per_basis)
        fit_map = _FIT_MAPS.get(key)
        if fit_map is not None:
            return fit_map @ Yw
        if key not in _SEEN_GRIDS:
            if len(_SEEN_GRIDS) >= 64:
                _SEEN_GRIDS.clear()
            _SEEN_GRIDS.add(key)
            return self._regress(s, Yw)
        fit_map = self._regress(s, np.eye(s.size))
        if len(_FIT_MAPS) >= 32:
            _FIT_MAPS.pop(next(iter(_FIT_MAPS)))
        _FIT_MAPS[key] = fit_map
        return fit_map @ Yw

    def _regress(self, s, values):
        """Spline-sample ``values`` (T, M) on the fit grid and regress the forcing."""
        n = s.size
        end = 'not-a-knot' if n >= 4 else (2, np.zeros(values.shape[1]))
        v0 = (values[1] - values[0]) / s[1]
        spline = CubicSpline(s, values, axis=0, bc_type=((1, v0), end))
        n_fit = max(n, self.fit_points_per_basis * self.n_basis)
        B, factor = self._basis_factor(n_fit)
        s_fit = np.linspace(0.0, 1.0, n_fit)
        y_fit, v, acc = spline(s_fit), spline(s_fit, 1), spline(s_fit, 2)
        target = acc - self.a_v * (self.b_v * (values[-1] - y_fit) - v)
        return cho_solve(factor, B.T @ target)

    def _basis_factor(self, n_fit):
        """Basis on the fit grid and the Cholesky factor of its ridge Gram matrix."""
        cached = self.__dict__.get('_basis_cache')
        if cached is not None and cached[0] == n_fit:
            return cached[1], cached[2]
        B = self.forcing_basis(np.linspace(0.0, 1.0, n_fit))
        gram = B.T @ B
        gram[np.diag_indices_from(gram)] += self.reg * np.trace(gram) / self.n_basis
        factor = cho_factor(gram)
        self._basis_cache = (n_fit, B, factor)
        return B, factor

    # ---------------------------------------------------------------- helpers
    def _check_fitted(self):
        if not self._fitted:
            raise RuntimeError('DMP is not fitted: call fit(t, Y) first')

    def _vector(self, name, val, default):
        if val is None:
            return default.copy()
        arr = np.asarray(val, dtype=float)
        if arr.shape != default.shape or not np.all(np.isfinite(arr)):
            raise ValueError(f'{name} must be a finite array of shape {default.shape}, '
                             f'got {np.shape(val)}')
        return arr

    @staticmethod
    def _positive(name, val):
        try:
            val = float(val)
        except (TypeError, ValueError):
            raise ValueError(f'{name} must be a float > 0, got {val!r}') from None
        if not (math.isfinite(val) and val > 0):
            raise ValueError(f'{name} must be a finite float > 0, got {val!r}')
        return val

    def _scale(self, y0w, gw):
        """Per-dimension scale (g - y0)/(g* - y0*) in the working frame (1 if degenerate)."""
        return np.where(np.isfinite(self._denom), (gw - y0w) / self._denom, 1.0)

    # ---------------------------------------------------------------- rollout
    def rollout(self, y0=None, goal=None, tau=1.0, dt=None, n_steps=None, v0=None):
        """
        Integrate the DMP open loop.

        Parameters
        ----------
        y0, goal : ndarray, shape (Q,), optional
            Start and goal (default: the demonstration's ``y0*``, ``g*``).
        tau : float
            Speed factor (> 0); the movement takes ``duration_ / tau`` seconds.
        dt : float, optional
            Output sample interval in seconds (default: ``duration_ / (tau (n_steps-1))``,
            the demonstration's sampling when ``n_steps`` is not given either).
        n_steps : int, optional
            Number of output samples including the start (default: enough to cover
            ``duration_ / tau``; the demonstration's length if ``dt`` is not given).
        v0 : ndarray, shape (Q,), optional
            Start velocity per second (default: ``tau`` times the demonstration's).

        Returns
        -------
        ndarray, shape (n_steps, Q)
            Positions at times ``0, dt, 2 dt, ...``.

        """
        self._check_fitted()
        y0 = self._vector('y0', y0, self.y0_)
        goal = self._vector('goal', goal, self.goal_)
        tau = self._positive('tau', tau)
        if n_steps is not None:
            if not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
                raise ValueError(f'n_steps must be an int >= 1, got {n_steps!r}')
            n_steps = int(n_steps)
        if dt is None:
            n = self.n_samples_ if n_steps is None else n_steps
            dt = self.duration_ / tau / max(n - 1, 1)
        else:
            dt = self._positive('dt', dt)
        if n_steps is None:
            n_steps = int(round(self.duration_ / tau / dt)) + 1
        rot = self.rotation_
        y0w, gw = rot @ y0, rot @ goal
        vw = self._v0w.copy() if v0 is None else \
            rot @ self._vector('v0', v0, self.y0_) * (self.duration_ / tau)
        h_out = dt * tau / self.duration_
        sub = max(1, int(math.ceil(h_out / self._h_max - 1e-9)))
        h = h_out / sub
        n_out = n_steps
        n_steps = (n_out - 1) * sub + 1
        k = np.arange(n_steps) * h
        p00, p01 = transition_arrays(k, self.a_v, self.b_v)[:2]
        out = gw + p00[:, None] * (y0w - gw) + p01[:, None] * vw
        if n_steps > 1:
            u = (self.forcing_basis(k[:-1] + 0.5 * h) @ self.weights_) * self._scale(y0w, gw)
            # impulse response of the position to a unit forcing held over step j
            p00h, p01h, _, _, _, _ = transition_arrays(k[:-1], self.a_v, self.b_v)
            g0h, g1h = transition(h, self.a_v, self.b_v)[4:]
            impulse = p00h * g0h + p01h * g1h
            out[1:] += fftconvolve(u, impulse[:, None], axes=0)[:n_steps - 1]
        return out[::sub] @ rot

    # ------------------------------------------------------------ step-by-step
    def reset(self, y0=None, goal=None, tau=1.0, v0=None):
        """
        Start a closed-loop run (phase 1, time 0) for :meth:`step`.

        Parameters
        ----------
        y0, goal : ndarray, shape (Q,), optional
            Start and goal (default: the demonstration's).
        tau : float
            Speed factor (> 0).
        v0 : ndarray, shape (Q,), optional
            Start velocity per second (default: ``tau`` times the demonstration's).

        Returns
        -------
        DMP
            self.

        """
        self._check_fitted()
        y0 = self._vector('y0', y0, self.y0_)
        goal = self._vector('goal', goal, self.goal_)
        self.tau = self._positive('tau', tau)
        rot = self.rotation_
        y0w, gw = rot @ y0, rot @ goal
        self._gw = gw
        self._goal = goal
        vw = self._v0w.copy() if v0 is None else \
            rot @ self._vector('v0', v0, self.y0_) * (self.duration_ / self.tau)
        self._uscale = self._scale(y0w, gw)
        # state buffer rows: position - goal, velocity (DMP clock), forcing
        self._buf = np.vstack([y0w - gw, vw, np.zeros_like(gw)])
        self._waug_scaled = np.hstack([self.weights_ * self._uscale,
                                       np.ones((self.n_basis, 1))])
        self._rate = self.tau / self.duration_
        self._last_dt = None
        self._identity = bool(np.array_equal(rot, np.eye(rot.shape[0])))
        self.s = 0.0
        self.time = 0.0
        self._running = True
        return self

    def step(self, dt, y=None, v=None):
        """
        Advance the DMP by ``dt`` seconds and return the new position.

        Parameters
        ----------
        dt : float
            Time step in seconds (> 0).
        y : ndarray, shape (Q,), optional
            Measured position to continue from (attractor property); default: the
            DMP's own state.
        v : ndarray, shape (Q,), optional
            Measured velocity per second; default: the DMP's own velocity.

        Returns
        -------
        ndarray, shape (Q,)
            Position after the step.

        """
        if not self._running:
            raise RuntimeError('call reset() before step()')
        if not (dt > 0 and dt < math.inf):
            raise ValueError(f'dt must be a finite float > 0, got {dt!r}')
        rot = self.rotation_
        if y is not None:
            y = np.asarray(y, dtype=float)
            if y.shape != self._gw.shape:
                raise ValueError(f'y must have shape {self._gw.shape}, got {y.shape}')
            self._buf[0] = (y if self._identity else rot @ y) - self._gw
        if v is not None:
            v = np.asarray(v, dtype=float)
            if v.shape != self._gw.shape:
                raise ValueError(f'v must have shape {self._gw.shape}, got {v.shape}')
            self._buf[1] = (v if self._identity else rot @ v) / self._rate
        if dt != self._last_dt:
            h_out = dt * self._rate
            self._sub = max(1, int(math.ceil(h_out / self._h_max - 1e-9)))
            self._h = h_out / self._sub
            p00, p01, p10, p11, g0, g1 = transition(self._h, self.a_v, self.b_v)
            self._coef = np.array([[p00, p01, g0], [p10, p11, g1]])
            self._last_dt = dt
        h = self._h
        buf = self._buf
        for _ in range(self._sub):
            xi = math.exp(-self.a_xi * (self.s + 0.5 * h))
            # log psi_i = -h_i (xi - c_i)^2 as a quadratic form in xi: one small matmul
            nd = np.exp(np.array((xi * xi, xi, 1.0)) @ self._quad) @ self._waug_scaled
            if nd[-1] > 1e-300:
                buf[2] = nd[:-1] * (xi / nd[-1])
            else:  # far beyond every centre: the nearest (last) basis dominates
                buf[2] = xi * self.weights_[-1] * self._uscale
            buf[:2] = self._coef @ buf
            self.s += h
        self.time += dt
        yw = buf[0] + self._gw
        return yw if self._identity else yw @ rot

    @property
    def velocity(self):
        """Return the velocity of the running DMP, per second, shape (Q,)."""
        if not self._running:
            raise RuntimeError('call reset() before reading velocity')
        return (self._buf[1] * self._rate) @ self.rotation_

    @property
    def phase(self):
        """Return the phase ``xi`` of the running DMP (1 at the start, -> 0)."""
        if not self._running:
            raise RuntimeError('call reset() before reading phase')
        return math.exp(-self.a_xi * self.s)
