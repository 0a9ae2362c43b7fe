"""Kinematics of the simulated robots: hand-computed poses, IK round trips, limits."""

from latent_control.robots import clamp, make_robot
from latent_control.robots.bimanual_arms import planar_fk, planar_ik
from latent_control.robots.lwr import _ry, _rz
from latent_control.robots.tracking import settle_time, TrackingPlant
import numpy as np
import pytest

LWR_TOTAL = 0.31 + 0.40 + 0.39 + 0.078


@pytest.mark.parametrize('name, dof, n_eff', [
    ('bimanual_hands', 4, 2), ('bimanual_arms', 4, 2), ('lwr', 7, 1)])
def test_common_api_shapes(name, dof, n_eff):
    robot = make_robot(name)
    assert robot.name == name
    assert len(robot.joint_names) == dof
    assert robot.lower.shape == robot.upper.shape == (dof,)
    assert np.all(robot.lower < robot.upper)
    q = np.random.default_rng(0).uniform(robot.lower, robot.upper, size=(5, 3, dof))
    eff = robot.end_effectors(q)
    assert eff.shape == (5, 3, n_eff, 3)
    # Batched equals one by one.
    assert np.allclose(eff[2, 1], robot.end_effectors(q[2, 1]))
    with pytest.raises(ValueError, match='q'):
        robot.end_effectors(np.zeros(dof + 1))


def test_unknown_robot():
    with pytest.raises(ValueError, match='robot must be one of'):
        make_robot('r2d2')


def test_joint_names():
    assert make_robot('bimanual_hands').joint_names == ['left_x', 'left_y', 'right_x', 'right_y']
    assert make_robot('bimanual_arms').joint_names == [
        'left_shoulder', 'left_elbow', 'right_shoulder', 'right_elbow']
    assert make_robot('lwr').joint_names == [f'lwr_joint_{i}' for i in range(1, 8)]


def test_lwr_limits_are_kuka():
    robot = make_robot('lwr')
    assert np.allclose(np.rad2deg(robot.upper), [170, 120, 170, 120, 170, 120, 170])
    assert np.allclose(robot.lower, -robot.upper)
    assert robot.within_limits(np.zeros(7))
    assert not robot.within_limits(np.array([0, 2.2, 0, 0, 0, 0, 0]))
    assert np.allclose(clamp(robot, np.full(7, 10.0)), robot.upper)


# ----------------------------------------------------------------- LWR forward kinematics
@pytest.mark.parametrize('q, position, rotation', [
    (np.zeros(7), [0, 0, LWR_TOTAL], np.eye(3)),
    # Shoulder pitched 90 deg: the arm lies along +x at shoulder height.
    ([0, np.pi / 2, 0, 0, 0, 0, 0], [0.868, 0, 0.31], _ry(np.pi / 2)),
    # ... and turned 90 deg about the base: along +y.
    ([np.pi / 2, np.pi / 2, 0, 0, 0, 0, 0], [0, 0.868, 0.31], _rz(np.pi / 2) @ _ry(np.pi / 2)),
    # Elbow bent 90 deg: upper arm up to (0, 0, 0.71), forearm and flange along +x.
    ([0, 0, 0, np.pi / 2, 0, 0, 0], [0.468, 0, 0.71], _ry(np.pi / 2)),
    # Wrist bent -90 deg: the flange points along -x from the wrist at 1.1 m.
    ([0, 0, 0, 0, 0, -np.pi / 2, 0], [-0.078, 0, 1.1], _ry(-np.pi / 2)),
    # Joint 7 only rotates the flange about its own axis.
    ([0, 0, 0, 0, 0, 0, 0.3], [0, 0, LWR_TOTAL], _rz(0.3)),
])
def test_lwr_fk_hand_computed(q, position, rotation):
    p, r = make_robot('lwr').pose(np.asarray(q, dtype=float))
    assert np.allclose(p, position, atol=1e-12)
    assert np.allclose(r, rotation, atol=1e-12)


def test_lwr_fk_general_hand_computed():
    # q2 = 1.2, q4 = -0.8 in the x-z plane: elbow and wrist by plane trigonometry.
    robot = make_robot('lwr')
    elbow, wrist, flange, _ = robot.frames(np.array([0, 1.2, 0, -0.8, 0, 0, 0]))
    assert np.allclose(elbow, [0.4 * np.sin(1.2), 0, 0.31 + 0.4 * np.cos(1.2)])
    assert np.allclose(wrist, elbow + 0.39 * np.array([np.sin(0.4), 0, np.cos(0.4)]))
    assert np.allclose(flange, wrist + 0.078 * np.array([np.sin(0.4), 0, np.cos(0.4)]))


def test_lwr_swivel_hand_computed():
    robot = make_robot('lwr')
    # Elbow below the shoulder-wrist line: swivel 0; above: pi.
    assert robot.swivel(np.array([0, 1.2, 0, -0.8, 0, 0, 0])) == pytest.approx(0.0, abs=1e-12)
    assert robot.swivel(np.array([0, 0.5, 0, 1.0, 0, 0, 0])) == pytest.approx(np.pi)
    # Turning the elbow sideways by q3 = +-90 deg (upper arm vertical, wrist along +x):
    # the elbow is then at -y / +y of the axis, i.e. a quarter turn.
    s1 = robot.swivel(np.array([0, 0.0, 0.0, 1.0, 0, 0, 0]))
    assert s1 == pytest.approx(np.pi)
    # The base rotation does not change the swivel angle.
    q = np.array([0.3, 0.7, -0.4, 1.1, 0.2, -0.5, 0.1])
    q_turned = q.copy()
    q_turned[0] += 0.9
    assert robot.swivel(q_turned) == pytest.approx(robot.swivel(q), abs=1e-12)
    # Stretched arm: undefined.
    assert np.isnan(robot.swivel(np.zeros(7)))


def _random_postures(robot, n, seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(robot.lower, robot.upper, size=(4 * n, 7))
    # Keep away from the stretched elbow, where the swivel angle is undefined.
    q = q[np.abs(np.sin(q[:, 3])) > 0.05]
    return q[:n]


def test_lwr_ik_round_trip_random_reachable_poses():
    robot = make_robot('lwr')
    qs = _random_postures(robot, 300, seed=1)
    worst_pos = worst_rot = worst_swivel = 0.0
    for q in qs:
        p, r = robot.pose(q)
        psi = robot.swivel(q)
        q_ik = robot.ik(p, r, psi)
        assert robot.within_limits(q_ik)
        p2, r2 = robot.pose(q_ik)
        worst_pos = max(worst_pos, np.abs(p2 - p).max())
        worst_rot = max(worst_rot, np.abs(r2 - r).max())
        worst_swivel = max(worst_swivel, abs(np.angle(np.exp(1j * (robot.swivel(q_ik) - psi)))))
        # The original posture is one of the solutions: the reference finds it.
        assert np.allclose(robot.ik(p, r, psi, reference=q), q, atol=1e-7)
    assert worst_pos < 1e-9
    assert worst_rot < 1e-9
    assert worst_swivel < 1e-9


@pytest.mark.parametrize('swivel', [0.0, 1.0, 2.5, 4.2, 5.9])
def test_lwr_ik_all_solutions_reach_pose_and_swivel(swivel):
    robot = make_robot('lwr')
    p = np.array([0.48, 0.1, 0.5])
    r = _rz(0.3) @ _ry(1.0)
    sols, branches = robot.ik_all(p, r, swivel)
    assert sols.shape == (8, 7)
    assert len({tuple(b) for b in branches}) == 8
    for q, b in zip(sols, branches):
        p2, r2 = robot.pose(q)
        assert np.allclose(p2, p, atol=1e-12)
        assert np.allclose(r2, r, atol=1e-12)
        assert np.angle(np.exp(1j * (robot.swivel(q) - swivel))) == pytest.approx(0, abs=1e-9)
        assert np.all(np.sign(q[[1, 3, 5]]) == b)


def test_lwr_ik_unreachable_raises():
    robot = make_robot('lwr')
    with pytest.raises(ValueError, match='unreachable'):
        robot.ik(np.array([2.0, 0, 0.3]), np.eye(3), 1.0)
    with pytest.raises(ValueError, match='position'):
        robot.ik(np.zeros(2), np.eye(3), 1.0)
    with pytest.raises(ValueError, match='rotation'):
        robot.ik(np.array([0.4, 0, 0.4]), 2 * np.eye(3), 1.0)


def test_lwr_ik_respects_limits_and_branch():
    robot = make_robot('lwr')
    p, r = np.array([0.5, 0.0, 0.5]), _ry(np.pi / 2)
    sols, branches = robot.ik_all(p, r, 3.0)
    inside = robot.within_limits(sols)
    assert inside.any() and not inside.all()
    bad_branch = branches[np.argmax(~inside)]
    with pytest.raises(ValueError, match='joint limits'):
        robot.ik(p, r, 3.0, branch=bad_branch)
    q = robot.ik(p, r, 3.0, branch=bad_branch, check_limits=False)
    assert not robot.within_limits(q)
    good_branch = branches[np.argmax(inside)]
    assert np.all(np.sign(robot.ik(p, r, 3.0, branch=good_branch)[[1, 3, 5]]) == good_branch)


def test_lwr_reference_continuation_never_flips_branch():
    # Along a straight path, solving each pose with the previous solution as reference
    # gives a continuous joint path on one branch.
    robot = make_robot('lwr')
    r = _ry(np.pi / 2)
    path = np.column_stack([np.full(200, 0.45), np.linspace(-0.4, 0.4, 200),
                            np.full(200, 0.5)])
    out = robot.ik_path(path, r, 1.0, reference=robot.ik(path[0], r, 1.0))
    assert np.allclose(robot.pose(out)[0], path, atol=1e-12)
    assert np.allclose(robot.swivel(out), 1.0, atol=1e-9)
    assert np.abs(np.diff(out, axis=0)).max() < 0.05
    signs = np.sign(out[:, [1, 3, 5]])
    assert np.all(signs == signs[0])


def test_lwr_ik_path_continuous_through_wrap():
    # Sweeping the swivel at a fixed pose drives joint 3 through +-pi: the path keeps
    # going (unwrapped, beyond the limits) while the wrapped default jumps branch.
    robot = make_robot('lwr')
    r, p = _ry(np.pi / 2), np.array([0.5, 0.0, 0.5])
    alphas = np.linspace(0.5, 5.5, 300)
    default = np.array([robot.ik(p, r, a, check_limits=False) for a in alphas])
    assert np.abs(np.diff(default, axis=0)).max() > 3.0
    path = robot.ik_path(np.tile(p, (300, 1)), r, alphas)
    assert np.abs(np.diff(path, axis=0)).max() < 0.1
    assert np.allclose(robot.swivel(path), alphas, atol=1e-9)
    assert np.abs(path).max() > np.pi


# ----------------------------------------------------------------------- bimanual arms
@pytest.mark.parametrize('q, left, right', [
    ([0, 0, np.pi / 2, 0], [2.2, 0], [0, 2.2]),
    ([np.pi / 2, -np.pi / 2, 0, np.pi / 2], [1.0, 1.2], [1.2, 1.0]),
    ([np.pi, 0, -np.pi / 2, np.pi], [-2.2, 0], [0, -0.2]),
])
def test_arms_fk_hand_computed(q, left, right):
    eff = make_robot('bimanual_arms').end_effectors(np.asarray(q, dtype=float))
    assert np.allclose(eff[0], [*left, 0], atol=1e-12)
    assert np.allclose(eff[1], [*right, 0], atol=1e-12)


@pytest.mark.parametrize('elbow_sign', [1, -1])
def test_arms_ik_round_trip_and_constraint(elbow_sign):
    robot = make_robot('bimanual_arms')
    rng = np.random.default_rng(3)
    hands = rng.uniform(-1.4, 1.4, size=(50, 2))
    hands = hands[(np.linalg.norm(hands, axis=1) > 0.3)]
    q = robot.ik(hands, elbow_sign=elbow_sign)
    eff = robot.end_effectors(q)
    assert np.allclose(eff[:, 0, :2], hands, atol=1e-12)
    assert np.allclose(eff[:, 1, :2], hands + [0.1, 0], atol=1e-12)
    assert np.all(np.sign(q[:, [1, 3]]) == elbow_sign)
    assert np.all(robot.constraint_error(q) < 1e-12)
    assert np.all((q >= robot.lower) & (q <= robot.upper))


def test_arms_constraint_error_closed_form():
    robot = make_robot('bimanual_arms')
    # Both hands stretched along +x: same point, 0.1 m short of the offset.
    assert robot.constraint_error(np.zeros(4)) == pytest.approx(0.1)
    with pytest.raises(ValueError, match='out of reach'):
        planar_ik(np.array([3.0, 0.0]))
    assert np.allclose(planar_fk(*planar_ik(np.array([0.3, 1.1]), -1)), [0.3, 1.1])


# ---------------------------------------------------------------------- bimanual hands
def test_hands_plant():
    robot = make_robot('bimanual_hands')
    assert np.allclose(robot.lower, -0.5) and np.allclose(robot.upper, 1.5)
    y = np.array([1.0, 1.0, 1.1, 1.0])
    eff = robot.end_effectors(y)
    assert np.allclose(eff, [[1, 1, 0], [1.1, 1, 0]])
    assert robot.constraint_error(y) == pytest.approx(0.0)
    assert robot.constraint_error(np.array([0, 0, 0, 0.1])) == pytest.approx(np.sqrt(0.02))
    # eq. 5.13 with B = I, clipped to the box.
    assert np.allclose(robot.step(y, np.array([1.0, -2.0, 0, 0]), 0.1), [1.1, 0.8, 1.1, 1.0])
    assert np.allclose(robot.step(y, np.array([10.0, 0, 0, 0]), 0.1), [1.5, 1, 1.1, 1])


@pytest.mark.parametrize('name', ['bimanual_hands', 'bimanual_arms', 'lwr'])
def test_home_inside_limits(name):
    robot = make_robot(name)
    assert np.all((robot.home >= robot.lower) & (robot.home <= robot.upper))


# ------------------------------------------------------------- tracking (sim_driver maths)
def _step_response(response, tau=0.1, dt=0.01, t_end=1.0):
    plant = TrackingPlant([-5.0], [5.0], [0.0], time_constant=tau, response=response)
    plant.set_target([1.0])
    t = np.arange(1, int(round(t_end / dt)) + 1) * dt
    return t, np.array([plant.step(dt)[0] for _ in t])


def test_first_order_step_response_closed_form():
    t, q = _step_response('first_order')
    assert np.allclose(q, 1.0 - np.exp(-t / 0.1), atol=1e-12)


def test_second_order_step_response_closed_form():
    t, q = _step_response('second_order')
    w = 10.0
    assert np.allclose(q, 1.0 - (1.0 + w * t) * np.exp(-w * t), atol=1e-12)
    assert np.all(q <= 1.0 + 1e-12)  # critically damped: no overshoot


@pytest.mark.parametrize('response', ['first_order', 'second_order'])
def test_step_is_independent_of_rate(response):
    # Exact discretisation: 10 steps of 1 ms equal one step of 10 ms.
    a = TrackingPlant([-5.0] * 2, [5.0] * 2, [0.0, 1.0], time_constant=0.2, response=response)
    b = TrackingPlant([-5.0] * 2, [5.0] * 2, [0.0, 1.0], time_constant=0.2, response=response)
    for p in (a, b):
        p.set_target([1.0, -1.0])
    for _ in range(10):
        a.step(0.001)
    b.step(0.01)
    assert np.allclose(a.position, b.position, atol=1e-12)
    assert np.allclose(a.velocity, b.velocity, atol=1e-9)


@pytest.mark.parametrize('response', ['first_order', 'second_order'])
def test_settle_time_matches_simulation(response):
    tau = 0.1
    t_settle = settle_time(tau, response, 0.99)
    t, q = _step_response(response, tau=tau, dt=0.0005, t_end=1.0)
    first = t[np.argmax(q >= 0.99)]
    assert first == pytest.approx(t_settle, abs=0.001)
    assert settle_time(tau, 'first_order', 0.99) == pytest.approx(0.4605, abs=1e-3)
    assert settle_time(tau, 'second_order', 0.99) == pytest.approx(0.6638, abs=1e-3)


def test_partial_targets_clamping_hold_reset():
    plant = TrackingPlant([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0], [0.0, 0.5, 0.0],
                          time_constant=0.05)
    clamped = plant.set_target([np.nan, 3.0, -0.5])
    assert clamped.tolist() == [False, True, False]
    assert np.allclose(plant.target, [0.0, 1.0, -0.5])
    for _ in range(100):
        plant.step(0.01)
    assert np.allclose(plant.position, [0.0, 1.0, -0.5], atol=1e-6)
    plant.set_target([0.9, np.nan, np.nan])
    plant.step(0.01)
    plant.hold()
    held = plant.position.copy()
    for _ in range(50):
        plant.step(0.01)
    assert np.allclose(plant.position, held)
    plant.reset()
    assert np.allclose(plant.position, [0.0, 0.5, 0.0]) and np.allclose(plant.velocity, 0)
    with pytest.raises(ValueError, match='target must have shape'):
        plant.set_target([0.0])
    with pytest.raises(ValueError, match='time_constant'):
        TrackingPlant([0.0], [1.0], [0.0], time_constant=0.0)
    with pytest.raises(ValueError, match='response'):
        TrackingPlant([0.0], [1.0], [0.0], response='third_order')


def test_measure_noise():
    plant = TrackingPlant([-1.0] * 3, [1.0] * 3, [0.0] * 3)
    rng = np.random.default_rng(0)
    samples = np.array([plant.measure(rng, 0.01) for _ in range(2000)])
    assert np.allclose(samples.std(axis=0), 0.01, rtol=0.1)
    assert np.array_equal(plant.measure(), np.zeros(3))
