"""
The 7-DOF light-weight arm (DLR LWR III / KUKA LWR proportions): kinematics and IK.

Kinematic model
---------------
An SRS arm (spherical shoulder, revolute elbow, spherical wrist) with joint axes
``z y z y z y z`` in the order base to flange. In the zero posture the arm points
straight up along the base z axis. The frames are chained as::

    T = Tz(d_bs) Rz(q1) Ry(q2) Rz(q3) Tz(d_se) Ry(q4) Rz(q5) Tz(d_ew) Ry(q6) Rz(q7) Tz(d_wf)

with ``d_bs = 0.31`` m (base to shoulder), ``d_se = 0.40`` m (upper arm),
``d_ew = 0.39`` m (forearm) and ``d_wf = 0.078`` m (wrist to flange). The shoulder
centre S is at ``(0, 0, d_bs)``, the wrist centre W at ``p - d_wf R[:, 2]`` for a
flange at position ``p`` with rotation ``R``. Joint limits are the KUKA LWR's:
+-170, 120, 170, 120, 170, 120, 170 degrees.

Elbow swivel angle
------------------
Fixing the flange pose leaves the elbow free on a circle around the shoulder-wrist
axis ``u = (W - S) / |W - S|`` (thesis 2.3.1 resolves this redundancy with a
"redundancy angle" alpha, after Dahm and Joublin 1997). Here the swivel angle
``psi`` in ``[0, 2 pi)`` is the right-handed rotation of the elbow about ``u``,
measured from the reference direction ``a``: the base's -z axis projected onto the
plane normal to ``u`` (``psi = 0``: elbow down, ``psi = pi``: elbow up). When ``u``
is within 1e-9 of vertical, the base +x axis is projected instead. The data sets in
:mod:`latent_control.demonstrations` use ``psi`` as the thesis's alpha.

Branches
--------
For one pose and swivel angle there are 8 joint solutions: the signs of ``q2``
(shoulder), ``q4`` (elbow) and ``q6`` (wrist); each sign flip also shifts the
neighbouring z joints by pi. :meth:`LWR.ik` picks the solution inside the limits
nearest a reference posture (``reference``), so a trajectory solved with the
previous solution as reference never flips branch; or an explicit ``branch``.

"""

import numpy as np

D_BS = 0.31
D_SE = 0.40
D_EW = 0.39
D_WF = 0.078
JOINT_NAMES = [f'lwr_joint_{i}' for i in range(1, 8)]
LIMITS_DEG = np.array([170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 170.0])
_EPS = 1e-12


def _axis_rotation(theta, axis):
    """Rotations by ``theta`` (...,) about axis 0 (x), 1 (y) or 2 (z), shape (..., 3, 3)."""
    c, s = np.cos(theta), np.sin(theta)
    i, j = (axis + 1) % 3, (axis + 2) % 3
    out = np.zeros(np.shape(theta) + (3, 3))
    out[..., i, i] = c
    out[..., i, j] = -s
    out[..., j, i] = s
    out[..., j, j] = c
    out[..., axis, axis] = 1.0
    return out


def _ry(theta):
    return _axis_rotation(theta, 1)


def _rz(theta):
    return _axis_rotation(theta, 2)


def _swivel_basis(u):
    """Orthonormal ``a, b`` normal to unit vectors ``u`` (..., 3): ``a`` from -z (or +x)."""
    down = np.zeros_like(u)
    down[..., 2] = -1.0
    x = np.zeros_like(u)
    x[..., 0] = 1.0
    vertical = np.abs(u[..., 2:3]) > 1.0 - 1e-9
    ref = np.where(vertical, x, down)
    a = ref - np.sum(ref * u, axis=-1, keepdims=True) * u
    a /= np.linalg.norm(a, axis=-1, keepdims=True)
    b = np.cross(u, a)
    return a, b


def rotation_from_rpy(roll, pitch, yaw):
    """
    Rotation matrix ``Rz(yaw) Ry(pitch) Rx(roll)``.

    Parameters
    ----------
    roll, pitch, yaw : float
        Radians.

    Returns
    -------
    numpy.ndarray, shape (3, 3)

    """
    return _rz(yaw) @ _ry(pitch) @ _axis_rotation(roll, 0)


class LWR:
    """
    Kinematics of the 7-DOF LWR (see the module docstring for frames and conventions).

    Attributes
    ----------
    name : str
        ``'lwr'``.
    joint_names : list of str
        ``lwr_joint_1`` ... ``lwr_joint_7``.
    lower, upper : numpy.ndarray, shape (7,)
        Joint limits, rad.
    n_effectors : int
        1 (the flange).
    home : numpy.ndarray, shape (7,)
        A default start posture inside the limits.

    """

    name = 'lwr'
    n_effectors = 1

    def __init__(self):
        self.joint_names = list(JOINT_NAMES)
        self.upper = np.deg2rad(LIMITS_DEG)
        self.lower = -self.upper
        # Near the middle of the position set (flange at about (0.48, 0.03, 0.61) m).
        self.home = np.array([-1.0, 0.89, 1.67, 1.77, -0.65, -1.15, -0.48])
        self.shoulder = np.array([0.0, 0.0, D_BS])
        self.lengths = {'base_shoulder': D_BS, 'upper_arm': D_SE,
                        'forearm': D_EW, 'wrist_flange': D_WF}

    # ----------------------------------------------------------------- checks
    def _check_q(self, q):
        q = np.asarray(q, dtype=float)
        if q.ndim < 1 or q.shape[-1] != 7:
            raise ValueError(f'q must have shape (..., 7), got {q.shape}')
        return q

    def _reference(self, reference):
        """Return the IK reference posture (7,): ``reference``, or zero if None."""
        return np.zeros(7) if reference is None else self._check_q(reference).reshape(7)

    def within_limits(self, q, margin=0.0):
        """
        Whether postures lie inside the joint limits.

        Parameters
        ----------
        q : array_like, shape (..., 7)
            Joint angles, rad.
        margin : float
            Required distance from each limit, rad.

        Returns
        -------
        numpy.ndarray of bool, shape (...,)

        """
        q = self._check_q(q)
        return np.all((q >= self.lower + margin) & (q <= self.upper - margin), axis=-1)

    # --------------------------------------------------------------------- FK
    def frames(self, q):
        """
        Elbow centre, wrist centre and flange pose.

        Parameters
        ----------
        q : array_like, shape (..., 7)
            Joint angles, rad.

        Returns
        -------
        elbow, wrist, flange : numpy.ndarray, shape (..., 3)
            Positions, m (the shoulder is fixed at ``(0, 0, 0.31)``).
        rotation : numpy.ndarray, shape (..., 3, 3)
            Flange orientation.

        """
        q = self._check_q(q)
        r = _rz(q[..., 0]) @ _ry(q[..., 1]) @ _rz(q[..., 2])
        elbow = self.shoulder + D_SE * r[..., :, 2]
        r = r @ _ry(q[..., 3]) @ _rz(q[..., 4])
        wrist = elbow + D_EW * r[..., :, 2]
        r = r @ _ry(q[..., 5]) @ _rz(q[..., 6])
        flange = wrist + D_WF * r[..., :, 2]
        return elbow, wrist, flange, r

    def pose(self, q):
        """
        Flange position and rotation (forward kinematics).

        Parameters
        ----------
        q : array_like, shape (..., 7)
            Joint angles, rad.

        Returns
        -------
        position : numpy.ndarray, shape (..., 3)
            m, base frame.
        rotation : numpy.ndarray, shape (..., 3, 3)
            Columns are the flange axes in the base frame.

        """
        _, _, flange, rot = self.frames(q)
        return flange, rot

    def end_effectors(self, q):
        """
        Flange position as the one end-effector.

        Parameters
        ----------
        q : array_like, shape (..., 7)
            Joint angles, rad.

        Returns
        -------
        numpy.ndarray, shape (..., 1, 3)
            m.

        """
        return self.pose(q)[0][..., None, :]

    def swivel(self, q):
        """
        Elbow swivel angle of postures (see the module docstring).

        Parameters
        ----------
        q : array_like, shape (..., 7)
            Joint angles, rad.

        Returns
        -------
        numpy.ndarray, shape (...,)
            Radians in ``[0, 2 pi)``; NaN where the elbow is on the shoulder-wrist
            axis (stretched arm), where the angle is undefined.

        """
        elbow, wrist, _, _ = self.frames(q)
        u = wrist - self.shoulder
        u /= np.linalg.norm(u, axis=-1, keepdims=True)
        a, b = _swivel_basis(u)
        e = elbow - self.shoulder
        ca = np.sum(e * a, axis=-1)
        cb = np.sum(e * b, axis=-1)
        psi = np.mod(np.arctan2(cb, ca), 2.0 * np.pi)
        return np.where(np.hypot(ca, cb) < 1e-12, np.nan, psi)

    # --------------------------------------------------------------------- IK
    def _check_pose(self, position, rotation):
        position = np.asarray(position, dtype=float)
        rotation = np.asarray(rotation, dtype=float)
        if position.shape != (3,):
            raise ValueError(f'position must have shape (3,), got {position.shape}')
        if rotation.shape != (3, 3):
            raise ValueError(f'rotation must have shape (3, 3), got {rotation.shape}')
        if not np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-6) or \
                np.linalg.det(rotation) < 0:
            raise ValueError('rotation must be a proper rotation matrix (3, 3)')
        return position, rotation

    def _shoulder_wrist(self, position, rotation):
        """Wrist centre, shoulder-to-wrist vector and distance of a pose, and its reach."""
        position, rotation = self._check_pose(position, rotation)
        wrist = position - D_WF * rotation[:, 2]
        sw = wrist - self.shoulder
        dist = np.linalg.norm(sw)
        return wrist, sw, dist, bool(abs(D_SE - D_EW) + 1e-9 < dist < D_SE + D_EW - 1e-9)

    def reachable(self, position, rotation):
        """
        Whether the wrist centre of a flange pose is within the arm's reach.

        Parameters
        ----------
        position, rotation
            Flange pose, as in :meth:`ik_all`.

        Returns
        -------
        bool
            True if ``|D_SE - D_EW| < |W - S| < D_SE + D_EW`` (joint limits not checked).

        """
        return self._shoulder_wrist(position, rotation)[3]

    def ik_all(self, position, rotation, swivel, reference=None):
        """
        All 8 closed-form IK solutions for a flange pose and swivel angle.

        Parameters
        ----------
        position : array_like, shape (3,)
            Flange position, m.
        rotation : array_like, shape (3, 3)
            Flange rotation.
        swivel : float
            Elbow swivel angle, rad.
        reference : array_like, shape (7,), or None
            Used only at singularities (``q2``, ``q4`` or ``q6`` = 0), where one of the
            adjacent z joints is free: it takes the reference's value.

        Returns
        -------
        solutions : numpy.ndarray, shape (8, 7)
            Rows ordered by branch ``(s_shoulder, s_elbow, s_wrist)`` in
            ``itertools.product((1, -1), repeat=3)`` order; angles wrapped to (-pi, pi].
        branches : numpy.ndarray of int, shape (8, 3)
            The sign of ``q2``, ``q4``, ``q6`` of each row.

        Raises
        ------
        ValueError
            If the wrist centre is out of reach.

        """
        wrist, sw, dist, reachable = self._shoulder_wrist(position, rotation)
        if not np.isfinite(swivel):
            raise ValueError(f'swivel must be finite, got {swivel}')
        ref = self._reference(reference)
        if not reachable:
            raise ValueError(
                f'pose unreachable: shoulder-wrist distance {dist:.4f} m outside '
                f'({abs(D_SE - D_EW):.3f}, {D_SE + D_EW:.3f})')
        u = sw / dist
        a, b = _swivel_basis(u)
        cos_beta = (D_SE ** 2 + dist ** 2 - D_EW ** 2) / (2.0 * D_SE * dist)
        sin_beta = np.sqrt(max(0.0, 1.0 - cos_beta ** 2))
        upper_dir = cos_beta * u + sin_beta * (np.cos(swivel) * a + np.sin(swivel) * b)
        elbow = self.shoulder + D_SE * upper_dir
        fore_dir = (wrist - elbow) / D_EW
        solutions = []
        branches = []
        for s_sh in (1, -1):
            q2 = s_sh * np.arctan2(np.hypot(upper_dir[0], upper_dir[1]), upper_dir[2])
            if abs(np.sin(q2)) < 1e-10:
                q1 = ref[0]
            else:
                q1 = np.arctan2(s_sh * upper_dir[1], s_sh * upper_dir[0])
            r12 = _rz(q1) @ _ry(q2)
            v = r12.T @ fore_dir
            for s_el in (1, -1):
                q4 = s_el * np.arctan2(np.hypot(v[0], v[1]), v[2])
                if abs(np.sin(q4)) < 1e-10:
                    q3 = ref[2]
                else:
                    q3 = np.arctan2(s_el * v[1], s_el * v[0])
                r04 = r12 @ _rz(q3) @ _ry(q4)
                w = r04.T @ rotation
                for s_wr in (1, -1):
                    q6 = s_wr * np.arctan2(np.hypot(w[0, 2], w[1, 2]), w[2, 2])
                    if abs(np.sin(q6)) < 1e-10:
                        q5 = ref[4]
                        # Rz(q5) Ry(q6) Rz(q7) with q6 in {0, pi}.
                        if w[2, 2] > 0:
                            q7 = np.arctan2(w[1, 0], w[0, 0]) - q5
                        else:
                            q7 = q5 + np.arctan2(w[1, 0], -w[0, 0])
                    else:
                        q5 = np.arctan2(s_wr * w[1, 2], s_wr * w[0, 2])
                        q7 = np.arctan2(s_wr * w[2, 1], -s_wr * w[2, 0])
                    q = np.array([q1, q2, q3, q4, q5, q6, q7])
                    solutions.append(np.angle(np.exp(1j * q)))
                    branches.append((s_sh, s_el, s_wr))
        return np.array(solutions), np.array(branches, dtype=int)

    def ik(self, position, rotation, swivel, *, reference=None, branch=None,
           check_limits=True):
        """
        Closed-form inverse kinematics for a flange pose and elbow swivel angle.

        Parameters
        ----------
        position, rotation, swivel
            Flange pose and elbow swivel angle, as in :meth:`ik_all`.
        reference : array_like, shape (7,), or None
            Choose the solution nearest this posture (Euclidean distance in joint
            space); pass the previous posture of a trajectory to stay on one branch.
            Default: nearest the zero posture.
        branch : sequence of 3 int in {1, -1}, or None
            Force the signs of ``(q2, q4, q6)`` instead of choosing by distance.
        check_limits : bool
            Only accept solutions inside the joint limits. If False and a
            ``reference`` is given, each joint angle is unwrapped to within pi of the
            reference (it may then exceed +-pi), so a path continued through
            ``reference`` never jumps by 2 pi.

        Returns
        -------
        numpy.ndarray, shape (7,)
            Joint angles, rad.

        Raises
        ------
        ValueError
            If the pose is out of reach, or no solution (of ``branch``) is inside
            the limits while ``check_limits``.

        """
        sols, branches = self.ik_all(position, rotation, swivel, reference=reference)
        ref = self._reference(reference)
        keep = np.ones(len(sols), dtype=bool)
        if branch is not None:
            branch = np.asarray(branch, dtype=int)
            if branch.shape != (3,) or not np.all(np.abs(branch) == 1):
                raise ValueError(f'branch must be 3 signs in {{1, -1}}, got {branch}')
            keep &= np.all(branches == branch, axis=1)
        if check_limits:
            keep &= self.within_limits(sols)
        elif reference is not None:
            # Continuity first: unwrap each joint to within pi of the reference, so a
            # path that crosses +-pi continues (beyond the limits) instead of jumping.
            sols = sols + 2.0 * np.pi * np.round((ref - sols) / (2.0 * np.pi))
        if not np.any(keep):
            raise ValueError(
                f'no IK solution inside the joint limits for swivel {swivel:.3f} rad'
                + ('' if branch is None else f' on branch {branch.tolist()}'))
        cand = sols[keep]
        return cand[np.argmin(np.sum((cand - ref) ** 2, axis=1))].copy()

    def ik_path(self, positions, rotation, swivel, *, reference=None, check_limits=False):
        """
        IK along a path with a consistent branch (each solution nearest the previous).

        Parameters
        ----------
        positions : array_like, shape (T, 3)
            Flange positions, m.
        rotation : array_like, shape (3, 3) or (T, 3, 3)
            Flange rotation(s).
        swivel : float or array_like, shape (T,)
            Swivel angle(s), rad.
        reference : array_like, shape (7,), or None
            The first solution is the one nearest this posture (default: zero).
        check_limits : bool
            Only accept solutions inside the limits (may then switch branch where the
            continued one leaves them); default False: continuity first.

        Returns
        -------
        numpy.ndarray, shape (T, 7)

        Raises
        ------
        ValueError
            If a pose is out of reach (or, with ``check_limits``, outside the limits).

        """
        positions = np.asarray(positions, dtype=float)
        if positions.ndim != 2 or positions.shape[1] != 3:
            raise ValueError(f'positions must have shape (T, 3), got {positions.shape}')
        n = len(positions)
        rotation = np.asarray(rotation, dtype=float)
        rotations = np.broadcast_to(rotation, (n, 3, 3)) if rotation.shape == (3, 3) \
            else rotation
        if rotations.shape != (n, 3, 3):
            raise ValueError(f'rotation must have shape (3, 3) or ({n}, 3, 3)')
        swivels = np.broadcast_to(np.asarray(swivel, dtype=float), (n,))
        out = np.empty((n, 7))
        ref = reference
        for k in range(n):
            ref = self.ik(positions[k], rotations[k], float(swivels[k]), reference=ref,
                          check_limits=check_limits)
            out[k] = ref
        return out
