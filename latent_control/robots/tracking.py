"""
Joint-space tracking of position targets: the response model of the simulated driver.

Two documented responses, both per joint and exact for any step ``dt`` (no
integration error, so the behaviour does not depend on the driver's rate):

``first_order`` (default)
    ``tau q' = target - q``. After a step of the target the error decays as
    ``exp(-t / tau)``: 63 % of a step after ``tau``, 95 % after ``3 tau``, 99 %
    after ``4.61 tau``; no overshoot.
``second_order``
    Critically damped, ``q'' = w^2 (target - q) - 2 w q'`` with ``w = 1 / tau``: the
    error of a step from rest decays as ``(1 + w t) exp(-w t)``: 95 % after
    ``4.74 tau``, 99 % after ``6.64 tau``; no overshoot, continuous velocity.

Targets and positions are clamped to the joint limits; at a limit the velocity is
zeroed. ``hold()`` makes the current position the target (and stops the joints).
Time is an argument: ``step(dt)`` advances by ``dt`` seconds.
"""

import numpy as np

RESPONSES = ('first_order', 'second_order')


def settle_time(time_constant, response='first_order', fraction=0.99):
    """
    Time after a step command until ``fraction`` of the step is covered (from rest).

    Parameters
    ----------
    time_constant : float
        tau, s.
    response : str
        ``'first_order'`` or ``'second_order'``.
    fraction : float
        In (0, 1).

    Returns
    -------
    float
        Seconds.

    """
    if not 0.0 < fraction < 1.0:
        raise ValueError(f'fraction must be in (0, 1), got {fraction}')
    if response == 'first_order':
        return float(time_constant * np.log(1.0 / (1.0 - fraction)))
    if response == 'second_order':
        # Solve (1 + x) exp(-x) = 1 - fraction for x = t / tau by Newton's method.
        x = 5.0
        for _ in range(50):
            g = (1.0 + x) * np.exp(-x) - (1.0 - fraction)
            x -= g / (-x * np.exp(-x))
        return float(time_constant * x)
    raise ValueError(f'response must be one of {list(RESPONSES)}, got {response!r}')


class TrackingPlant:
    """
    Joints that follow position targets with a first- or second-order response.

    Parameters
    ----------
    lower, upper : array_like, shape (D,)
        Joint limits.
    initial : array_like, shape (D,)
        Start (and reset) position; clamped to the limits.
    time_constant : float
        tau, s (> 0).
    response : str
        ``'first_order'`` or ``'second_order'`` (see the module docstring).

    Attributes
    ----------
    position, velocity, target : numpy.ndarray, shape (D,)

    """

    def __init__(self, lower, upper, initial, *, time_constant=0.1, response='first_order'):
        self.lower = np.asarray(lower, dtype=float).copy()
        self.upper = np.asarray(upper, dtype=float).copy()
        if self.lower.ndim != 1 or self.lower.shape != self.upper.shape:
            raise ValueError(
                f'lower and upper must have the same shape (D,), got {self.lower.shape} '
                f'and {self.upper.shape}')
        if not np.all(self.lower <= self.upper):
            raise ValueError('lower must be <= upper')
        if not time_constant > 0:
            raise ValueError(f'time_constant must be > 0, got {time_constant}')
        if response not in RESPONSES:
            raise ValueError(f'response must be one of {list(RESPONSES)}, got {response!r}')
        self.time_constant = float(time_constant)
        self.response = response
        self.initial = self._check(initial, 'initial')
        self.reset()

    @property
    def dim(self):
        """Return the number of joints D."""
        return len(self.lower)

    def _check(self, values, name):
        values = np.asarray(values, dtype=float)
        if values.shape != self.lower.shape:
            raise ValueError(f'{name} must have shape ({self.dim},), got {values.shape}')
        return np.clip(values, self.lower, self.upper)

    def reset(self, position=None):
        """
        Put the joints at rest at ``position`` (default: the initial position).

        Parameters
        ----------
        position : array_like, shape (D,), or None
            Clamped to the limits.

        """
        q = self.initial if position is None else self._check(position, 'position')
        self.position = q.copy()
        self.velocity = np.zeros(self.dim)
        self.target = q.copy()

    def set_target(self, target):
        """
        Set new targets; NaN entries keep the joint's current target.

        Parameters
        ----------
        target : array_like, shape (D,)
            Positions; NaN for joints not commanded.

        Returns
        -------
        numpy.ndarray of bool, shape (D,)
            Which commanded entries were clamped to a limit.

        """
        target = np.asarray(target, dtype=float)
        if target.shape != self.lower.shape:
            raise ValueError(f'target must have shape ({self.dim},), got {target.shape}')
        given = ~np.isnan(target)
        clipped = np.clip(target, self.lower, self.upper)
        self.target = np.where(given, clipped, self.target)
        return given & (clipped != target)

    def hold(self):
        """Stop at the current position: it becomes the target, the velocity zero."""
        self.target = self.position.copy()
        self.velocity = np.zeros(self.dim)

    def step(self, dt):
        """
        Advance the joints by ``dt`` seconds towards the target.

        Parameters
        ----------
        dt : float
            s, >= 0.

        Returns
        -------
        numpy.ndarray, shape (D,)
            The new position.

        """
        dt = float(dt)
        if not dt >= 0:
            raise ValueError(f'dt must be >= 0, got {dt}')
        err = self.position - self.target
        if self.response == 'first_order':
            decay = np.exp(-dt / self.time_constant)
            new_err = err * decay
            self.velocity = -new_err / self.time_constant
        else:
            w = 1.0 / self.time_constant
            decay = np.exp(-w * dt)
            c = self.velocity + w * err
            new_err = (err + c * dt) * decay
            self.velocity = (self.velocity - w * c * dt) * decay
        position = self.target + new_err
        at_limit = (position <= self.lower) | (position >= self.upper)
        self.position = np.clip(position, self.lower, self.upper)
        self.velocity = np.where(at_limit, 0.0, self.velocity)
        return self.position.copy()

    def measure(self, rng=None, noise_std=0.0):
        """
        Return the measured position: true position plus Gaussian sensor noise.

        Parameters
        ----------
        rng : numpy.random.Generator or None
            Required when ``noise_std > 0``.
        noise_std : float
            Standard deviation of the noise, joint units.

        Returns
        -------
        numpy.ndarray, shape (D,)

        """
        if noise_std > 0:
            if rng is None:
                raise ValueError('rng is required when noise_std > 0')
            return self.position + rng.normal(scale=noise_std, size=self.dim)
        return self.position.copy()
