"""NMPC's pieces against independent computations: condensing, the QP step, the reference."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from uv_casadi import build_model
from uv_casadi.control import (
    ACROSS_SPREAD,
    DEFAULT_CURRENT_THRESHOLD,
    MpcOptions,
    NonlinearMPC,
    Reference,
    attitude_error,
    heading_into_current,
    unwrap_near,
)
from uv_casadi.errors import InputError
from uv_casadi.model.vehicle import VehicleModel


@pytest.fixture(scope="module")
def model() -> VehicleModel:
    return build_model(terms="full")


@pytest.fixture(scope="module")
def mpc(model: VehicleModel) -> NonlinearMPC:
    return NonlinearMPC(model, Reference.hold([1.0, 0.5, 0.2, 0.0, 0.0, 0.3]), intervals=12)


def dense_weights(ctl: NonlinearMPC, ref_X: np.ndarray) -> np.ndarray:
    """The stacked state weight (12 N x 12 N) built from the options, independently of the
    controller's own: block k is diag(position, attitude, velocity, rate) plus ``across``
    times n n' on the horizontal position, n = (-sin psi, cos psi) across the reference's
    yaw at stage k + 1, the last block times ``terminal_factor``."""
    opts = ctl.options
    N = opts.intervals
    diag = np.concatenate([opts.weight(k, 3) for k in ("position", "attitude", "velocity",
                                                       "rate")])  # fmt: skip
    a = float(opts.weight("across", 1)[0])
    Q = np.zeros((12 * N, 12 * N))
    for k in range(N):
        psi = ref_X[k + 1, 5]
        n = np.array([-np.sin(psi), np.cos(psi)])
        block = np.diag(diag)
        block[:2, :2] += a * np.outer(n, n)
        if k == N - 1:
            block *= opts.terminal_factor
        Q[12 * k : 12 * k + 12, 12 * k : 12 * k + 12] = block
    return Q


@pytest.mark.parametrize("across", [0.0, 7000.0])
def test_condensing_equals_the_dense_products(model: VehicleModel, across: float) -> None:
    """The backward recursions give G'QG + R + S D'D, G'Q y and G'Q Phi of the stacked
    matrices, also with the across weight on a reference that turns (a full Q block per
    stage), compiled or not."""
    rng = np.random.default_rng(0)
    N = 12
    ref_X, ref_U = np.zeros((N + 1, 12)), np.zeros((N, 4))
    ref_X[:, 5] = np.linspace(-2.5, 2.0, N + 1)  # every quadrant of the heading
    X = 0.1 * rng.standard_normal((N + 1, 12))
    X[:, 5] += ref_X[:, 5]
    U = rng.standard_normal((N, 4))
    for compiled in (True, False):
        mpc = NonlinearMPC(model, Reference.hold([1.0, 0.5, 0.2, 0.0, 0.0, 0.3]), intervals=N,
                           weights={"across": across}, compiled=compiled)  # fmt: skip
        m = mpc.n_thrusters
        numbers = np.array(mpc.euler.numbers)
        cond = mpc._condense(X, U, ref_X, ref_U, numbers)
        lin = cond["lin"]
        G = lin["Gam"][1:].reshape(12 * N, m * N)
        P = lin["Phi"][1:].reshape(12 * N, 12)
        y0 = (X[1:] + lin["c"][1:] - ref_X[1:]).ravel()
        QG = dense_weights(mpc, ref_X) @ G
        H = G.T @ QG + mpc._r * np.eye(m * N) + mpc._s * mpc._DtD
        g0 = QG.T @ y0 + mpc._r * U.ravel() + mpc._s * (mpc._D.T @ (mpc._D @ U.ravel()))
        assert np.allclose(cond["H"], H, rtol=1e-12, atol=1e-9 * np.abs(H).max()), compiled
        assert np.allclose(cond["g0"], g0, rtol=1e-12, atol=1e-9 * np.abs(g0).max()), compiled
        assert np.allclose(cond["Gx"], QG.T @ P, rtol=1e-12,
                           atol=1e-9 * np.abs(cond["Gx"]).max()), compiled  # fmt: skip


def test_the_across_weight_costs_sway_alone(model: VehicleModel) -> None:
    """``stage_weights`` and the objective: with ``across = a``, a horizontal offset d across
    the reference's heading costs (position + a) d^2 per stage, one along it position d^2,
    and the two do not couple; with a = 0 the matrix is the diagonal it was."""
    N, a, q = 6, 9000.0, 3000.0
    plain = NonlinearMPC(model, Reference.hold([0.0] * 6), intervals=N, terminal_factor=1.0,
                         weights={"across": 0.0})  # fmt: skip
    ctl = NonlinearMPC(model, Reference.hold([0.0] * 6), intervals=N, terminal_factor=1.0,
                       weights={"across": a})  # fmt: skip
    for psi in (0.0, 0.7, 2.0, -2.9):
        ref_X = np.zeros((N + 1, 12))
        ref_X[:, 5] = psi
        W = ctl.stage_weights(ref_X)
        assert W.shape == (N, 13)
        Q2 = np.array([[W[0, 0], W[0, 12]], [W[0, 12], W[0, 1]]])
        along = np.array([np.cos(psi), np.sin(psi)])
        across = np.array([-np.sin(psi), np.cos(psi)])
        assert along @ Q2 @ along == pytest.approx(q, rel=1e-12)
        assert across @ Q2 @ across == pytest.approx(q + a, rel=1e-12)
        assert along @ Q2 @ across == pytest.approx(0.0, abs=1e-9 * a)
        assert np.array_equal(plain.stage_weights(ref_X)[:, 12], np.zeros(N))
        assert np.array_equal(plain.stage_weights(ref_X)[:, :12], plain._q_diag)
        # the objective of a hull offset 1 cm along, then across, at rest, no thrust
        for direction, weight in ((along, q), (across, q + a)):
            X = ref_X.copy()
            X[:, :2] += 0.01 * direction
            ctl._u_prev = np.zeros(4)
            cost = ctl._cost(X, np.zeros((N, 4)), ref_X, np.zeros((N, 4)))
            assert cost == pytest.approx(N * weight * 1e-4, rel=1e-12)


def test_the_across_weight_shrinks_with_the_position_spread(model: VehicleModel) -> None:
    """With the position's covariance C set, stage k's across weight is across / (1 + n' C n /
    ACROSS_SPREAD^2), n across the reference's heading: an isotropic spread of ACROSS_SPREAD
    halves it, one along the heading leaves it whole, one across it at ten times the
    spread leaves a 101st; ``None`` gives it back, and bad covariances are refused by name."""
    N, a = 4, 27000.0
    ctl = NonlinearMPC(model, Reference.hold([0.0] * 6), intervals=N, terminal_factor=1.0)
    assert float(ctl.options.weight("across", 1)[0]) == a  # the default
    psi = 0.6
    ref_X = np.zeros((N + 1, 12))
    ref_X[:, 5] = psi
    along = np.array([np.cos(psi), np.sin(psi)])
    across = np.array([-np.sin(psi), np.cos(psi)])

    def across_weight() -> float:
        W = ctl.stage_weights(ref_X)[0]
        Q2 = np.array([[W[0], W[12]], [W[12], W[1]]])
        assert along @ Q2 @ along == pytest.approx(3000.0, rel=1e-12)  # along: untouched
        return float(across @ Q2 @ across) - 3000.0

    assert ctl.position_covariance is None
    assert across_weight() == pytest.approx(a, rel=1e-12)
    s0 = ACROSS_SPREAD
    ctl.set_position_covariance(s0**2 * np.eye(2))
    assert across_weight() == pytest.approx(a / 2, rel=1e-12)
    ctl.set_position_covariance(0.04 * np.outer(along, along))  # 0.2 m, all along the heading
    assert across_weight() == pytest.approx(a, rel=1e-9)
    C = (10 * s0) ** 2 * np.outer(across, across)
    ctl.set_position_covariance(C)
    assert across_weight() == pytest.approx(a / 101, rel=1e-9)
    assert np.array_equal(ctl.position_covariance, C)  # type: ignore[arg-type]
    ctl.reset()  # a new run keeps it
    assert across_weight() == pytest.approx(a / 101, rel=1e-9)
    ctl.set_position_covariance(None)
    assert across_weight() == pytest.approx(a, rel=1e-12)
    kept = s0**2 * np.array([[2.0, 0.5], [0.5, 1.0]])
    ctl.set_position_covariance(kept)
    for bad in (np.eye(3), [[1.0, 0.5], [0.0, 1.0]], [[-1.0, 0.0], [0.0, 1.0]],
                [[np.nan, 0.0], [0.0, 1.0]], "wide",
                [[1e-6, 1e-5], [1e-5, 1e-6]]):  # fmt: skip  # the last indefinite
        with pytest.raises(InputError, match="cov"):
            ctl.set_position_covariance(bad)
    assert np.array_equal(ctl.position_covariance, kept)  # type: ignore[arg-type]
    # a semi-definite one (all the spread along one line) is a covariance
    ctl.set_position_covariance(s0**2 * np.ones((2, 2)))


def test_sensitivities_match_finite_differences(mpc: NonlinearMPC) -> None:
    """Gamma's block (k, j) is d x_k / d u_j of the shooting map, by central differences."""
    N, m = mpc.options.intervals, mpc.n_thrusters
    X0 = np.zeros((N + 1, 12))
    U = np.tile([2.0, 2.0, 2.2, 2.2], (N, 1))
    numbers = np.array(mpc.euler.numbers)
    # a consistent trajectory: the states the thrusts give
    h = mpc.options.interval

    def rollout(Uu: np.ndarray) -> np.ndarray:
        Y = X0.copy()
        for k in range(N):
            nxt, _, _ = mpc._kernel(np.repeat(Y[k : k + 1], N, axis=0), Uu, h, numbers)
            Y[k + 1] = nxt[k]
        return Y

    X = rollout(U)
    lin = mpc._linearise(X, U, numbers)
    assert lin["gap"] < 1e-12

    j, i, eps = 2, 1, 1e-5
    Up, Um = U.copy(), U.copy()
    Up[j, i] += eps
    Um[j, i] -= eps
    fd = (rollout(Up) - rollout(Um)) / (2 * eps)
    assert np.allclose(lin["Gam"][:, :, j * m + i], fd, rtol=1e-4, atol=1e-7)


def test_unconstrained_step_equals_the_qp_solver(mpc: NonlinearMPC) -> None:
    """Where no bound is active, the Cholesky step is the QP solver's solution."""
    N, m = mpc.options.intervals, mpc.n_thrusters
    numbers = np.array(mpc.euler.numbers)
    ref_X, ref_U = mpc.reference.sample(mpc.options.interval * np.arange(N + 1))
    X, U = np.zeros((N + 1, 12)), np.zeros((N, m))
    cond = mpc._condense(X, U, ref_X, ref_U, numbers)
    e0 = np.zeros(12)
    fast, ok = mpc._qp_step(cond, U, e0)
    assert ok and np.all(np.abs(fast) < 40)
    slow = mpc._qp(h=cond["H"], g=cond["g0"], a=cond["A"], lba=cond["lba"], uba=cond["uba"],
                   lbx=-40 - U.ravel(), ubx=40 - U.ravel())  # fmt: skip
    assert np.allclose(fast, np.asarray(slow["x"]).ravel(), atol=1e-6)


def test_active_bounds_go_to_the_qp_and_hold(model: VehicleModel) -> None:
    """A far target saturates the thrusts: every one stays within the controller's bounds."""
    ctl = NonlinearMPC(model, Reference.hold([10.0, 0, 0, 0, 0, 0]), intervals=10,
                       thrust_min=-5.0, thrust_max=5.0)  # fmt: skip
    step = ctl.control(0.0, np.zeros(12), np.zeros(3))
    assert step.status == "ok"
    assert np.all(step.thrusts <= 5.0 + 1e-9) and np.all(step.thrusts >= -5.0 - 1e-9)
    assert np.isclose(step.thrust.max(), 5.0, atol=1e-6)  # pushing as hard as allowed


def test_a_converged_solution_needs_no_step(model: VehicleModel) -> None:
    """SQP from its own solution at the same time and state: (nearly) no change.

    Gauss-Newton converges linearly where the residuals are not zero, so a step or two
    below the tolerance may follow."""
    ctl = NonlinearMPC(model, Reference.hold([1.0, 0, 0, 0, 0, 0]), intervals=10, method="sqp")
    first = ctl.control(0.0, np.zeros(12), np.zeros(3))
    assert first.status == "ok"
    X, U = ctl.solution  # type: ignore[misc]
    ctl._t = 0.0  # the same grid again: the shift is the identity
    ctl._u_prev = np.zeros(4)  # and the same thrust before it
    again = ctl.control(0.0, X[0], np.zeros(3))
    assert again.status == "ok" and again.iterations <= 3
    assert np.allclose(again.thrusts, U, atol=5e-3)


def test_deadline_flags_and_applies_the_shifted_solution(model: VehicleModel) -> None:
    """A budget no step can meet: every step is flagged, the loop goes on, thrusts in bounds."""
    ctl = NonlinearMPC(model, Reference.hold([1.0, 0, 0, 0, 0, 0]), intervals=10,
                       deadline=1e-9)  # fmt: skip
    for k in range(3):
        step = ctl.control(0.1 * k, np.zeros(12), np.zeros(3))
        assert step.status == "deadline" and step.flagged
        assert np.all(np.abs(step.thrust) <= 40.0)
    assert ctl.n_flagged == 3


def test_a_diverged_iterate_is_simulated_afresh_and_flagged(model: VehicleModel) -> None:
    """An iterate whose nodes no longer join (here: every other node 10 m off, as a diverged
    real-time iteration leaves them) is re-simulated from its first node: the step is
    flagged "reseeded", its prediction is a trajectory of the model again, and the next step
    is an ordinary one."""
    ctl = NonlinearMPC(model, Reference.hold([1.0, 0.0, 0.0, 0.0, 0.0, 0.0]), intervals=12)
    x = np.zeros(12)
    ctl.control(0.0, x)  # the first step starts from the reference
    ctl.control(0.1, x)
    assert ctl._X is not None
    ctl._X[1::2, 0] += 10.0
    step = ctl.control(0.2, x)
    assert step.status == "reseeded" and np.all(np.isfinite(step.states))
    assert np.all(step.thrust >= ctl.thrust_min) and np.all(step.thrust <= ctl.thrust_max)
    assert np.abs(np.diff(step.states[:, 0])).max() < 0.5  # no trace of the diverged nodes
    assert ctl.control(0.3, x).status == "ok"


def test_reference_tracks_then_holds_and_faces_the_current() -> None:
    times = np.array([0.0, 1.0, 2.0])
    states = np.zeros((3, 12))
    states[:, 0] = [0.0, 1.0, 2.0]
    states[:, 5] = [3.0, 3.1, 3.2]
    ref = Reference(times, states, np.array([[1.0] * 4, [2.0] * 4]))
    X, U = ref.sample(np.array([0.5, 1.5, 2.5, 3.5]))
    assert np.allclose(X[:, 0], [0.5, 1.5, 2.0, 2.0])
    assert np.allclose(U[:, 0], [1.0, 2.0, 0.0])
    assert np.all(X[2:, 6:] == 0)
    # a strong current: the held heading faces it, the turn toward it limited in rate
    c = np.array([0.0, -0.3, 0.0])  # water flowing west: face east
    assert np.isclose(heading_into_current(c), np.pi / 2)
    X, _ = ref.sample(np.array([3.0, 4.0, 10.0]), c, yaw_now=3.2)
    goal = unwrap_near(np.pi / 2, 3.2)
    assert np.isclose(X[0, 5], 3.2)
    assert np.isclose(X[1, 5], 3.2 + np.sign(goal - 3.2) * ref.turn_rate)
    assert np.isclose(X[2, 5], goal)
    # a weak one: the plan's heading
    assert np.isclose(ref.held_pose(np.array([0.01, 0, 0]))[5], 3.2)


def test_attitude_error_is_the_rotation_angle() -> None:
    assert np.isclose(attitude_error([0, 0, 0.3], [0, 0, -0.2])[0], 0.5)
    assert np.isclose(attitude_error([0, 0, np.pi - 0.1], [0, 0, -np.pi + 0.1])[0], 0.2)
    # a roll and a pitch of a: sqrt-composed, symmetric
    a = attitude_error([0.1, 0.2, 0.3], [0.0, 0.0, 0.0])[0]
    b = attitude_error([0.0, 0.0, 0.0], [0.1, 0.2, 0.3])[0]
    assert np.isclose(a, b) and 0.3 < a < 0.6


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"horizon": -1.0}, "horizon"),
        ({"intervals": 1}, "intervals"),
        ({"method": "newton"}, "method"),
        ({"weights": {"speed": 1.0}}, "weights"),
        ({"depth_window": (2.0, 1.0)}, "depth_window"),
        ({"obstacles": [(1, 2, 3)]}, "obstacles[0]"),
        ({"deadline": 0.0}, "deadline"),
    ],
)
def test_bad_options_name_the_argument(kwargs: dict[str, Any], argument: str) -> None:
    with pytest.raises(InputError) as err:
        MpcOptions(**kwargs)
    assert err.value.argument == argument


def test_a_model_without_current_is_refused() -> None:
    with pytest.raises(InputError, match="current"):
        NonlinearMPC(build_model(terms="restoring"), Reference.hold([0, 0, 0, 0, 0, 0]))


def test_chained_substeps_equal_the_jacobian_of_the_whole_interval(model: VehicleModel) -> None:
    """The interval Function chains one sub-step's Jacobians (A = A2 A1, B = A2 B1 + B2):
    the same as differentiating the two RK4 steps as one expression."""
    import casadi as ca

    from uv_casadi.control.mpc import _interval_function
    from uv_casadi.simulation.integrators import numbers_step

    euler = model.with_kinematics("euler")
    step = numbers_step(euler, "rk4")
    x, u = ca.SX.sym("x", 12), ca.SX.sym("u", 4)
    h, p = ca.SX.sym("h"), ca.SX.sym("p", step.size1_in(3))
    xn = step(step(x, u, h / 2, p)[0], u, h / 2, p)[0]
    whole = ca.Function("whole", [x, u, h, p], [xn, ca.jacobian(xn, x), ca.jacobian(xn, u)])
    rng = np.random.default_rng(3)
    args = (0.3 * rng.standard_normal(12), 10 * rng.standard_normal(4), 0.2,
            np.array(euler.numbers))  # fmt: skip
    for a, b in zip(_interval_function(euler, 2)(*args), whole(*args), strict=True):
        a, b = np.asarray(a), np.asarray(b)
        assert np.allclose(a, b, rtol=1e-12, atol=1e-12 * np.abs(b).max())


def test_the_substep_is_the_simulators_rk4_step_bit_for_bit(model: VehicleModel) -> None:
    """The sub-step carries its Jacobians through the stages by hand: its next state is still
    numbers_step's, the same stages summed in the same order."""
    from uv_casadi.control.mpc import _substep_function
    from uv_casadi.simulation.integrators import numbers_step

    euler = model.with_kinematics("euler")
    rng = np.random.default_rng(5)
    for _ in range(3):
        args = (0.5 * rng.standard_normal(12), 20 * rng.standard_normal(4), 0.1,
                np.array(euler.numbers))  # fmt: skip
        mine = np.asarray(_substep_function(euler)(*args)[0])
        assert np.array_equal(mine, np.asarray(numbers_step(euler, "rk4")(*args)[0]))


def test_compiled_and_interpreted_condensing_agree(model: VehicleModel) -> None:
    """The C recursions (one call each) and the numpy ones (no compiler) give the same
    condensed problem, constraint rows (a depth window and an obstacle) included."""
    kw: dict[str, Any] = {"intervals": 9, "depth_window": (-1.0, 3.0),
                          "obstacles": [(2.0, 0.0, 0.0, 0.5)],
                          "weights": {"across": 5000.0}}  # fmt: skip
    ref = Reference.hold([1.0, 0.5, 0.2, 0.0, 0.0, 0.3])
    fast = NonlinearMPC(model, ref, compiled=True, **kw)
    if not fast._kernel.is_compiled:
        pytest.skip("no C compiler")
    slow = NonlinearMPC(model, ref, compiled=False, **kw)
    assert not slow._kernel.is_compiled
    rng = np.random.default_rng(1)
    N, m = 9, fast.n_thrusters
    X, U = 0.2 * rng.standard_normal((N + 1, 12)), 5 * rng.standard_normal((N, m))
    ref_X, ref_U = 0.1 * rng.standard_normal((N + 1, 12)), rng.standard_normal((N, m))
    numbers = np.array(fast.euler.numbers)
    a = fast._condense(X, U, ref_X, ref_U, numbers)
    b = slow._condense(X, U, ref_X, ref_U, numbers)
    for key in ("H", "g0", "Gx", "k0", "K", "A", "A_x", "lba", "uba"):
        scale = np.abs(b[key][np.isfinite(b[key])]).max()
        assert np.allclose(a[key], b[key], rtol=1e-11, atol=1e-12 * scale), key
    for key in ("A", "Bt", "d", "Phi", "c", "Gam"):
        va, vb = a["lin"][key], b["lin"][key]
        assert np.allclose(va, vb, rtol=1e-11, atol=1e-12 * np.abs(vb).max()), key
    assert np.array_equal(a["H"], a["H"].T)


def test_the_shifted_guess_interpolates_the_previous_solution(mpc: NonlinearMPC) -> None:
    """The previous states on the new grid are np.interp's, column by column (ends held)."""
    N, m = mpc.options.intervals, mpc.n_thrusters
    rng = np.random.default_rng(2)
    mpc._X, mpc._U, mpc._t = rng.standard_normal((N + 1, 12)), rng.standard_normal((N, m)), 1.0
    try:
        for t in (1.0, 1.07, 1.1, 1.0 + 2.5 * mpc.options.interval, 1.0 + 2 * N):
            X, U = mpc._guess(t, np.zeros(3))
            grid = t + mpc.options.interval * np.arange(N + 1)
            old = 1.0 + mpc.options.interval * np.arange(N + 1)
            want = np.column_stack([np.interp(grid, old, mpc._X[:, j]) for j in range(12)])
            assert np.allclose(X, want, rtol=0, atol=1e-14)
            k = np.clip(np.searchsorted(old, grid[:-1], side="right") - 1, 0, N - 1)
            assert np.array_equal(U, mpc._U[k])
    finally:
        mpc.reset()


def test_a_hessian_indefinite_by_rounding_is_regularised_for_the_qp(mpc: NonlinearMPC) -> None:
    """Sensitivities grown huge leave the condensed Hessian at ~1e16 with eigenvalues of
    rounding noise below zero: no Cholesky, and a QP solver may refuse it.  The step is then
    the QP's with 1e-12 of the largest diagonal entry added: within the bounds, and the
    minimiser of that regularised problem."""
    N, m = mpc.options.intervals, mpc.n_thrusters
    n = N * m
    rng = np.random.default_rng(4)
    Qo, _ = np.linalg.qr(rng.standard_normal((n, n)))
    eig = np.full(n, 1.0)
    eig[0], eig[1] = 1e16, -50.0  # -50: rounding noise on a 1e16 matrix
    H = (Qo * eig) @ Qo.T
    H = 0.5 * (H + H.T)
    g = rng.standard_normal(n)
    cond = {"finite": True, "k0": None, "K": None, "H": H, "g0": g, "Gx": np.zeros((n, 12)),
            "A": np.zeros((0, n)), "A_x": np.zeros((0, 12)), "lba": np.zeros(0),
            "uba": np.zeros(0)}  # fmt: skip
    U = np.zeros((N, m))
    du, ok = mpc._qp_step(cond, U, np.zeros(12))
    assert ok
    assert np.all(du >= mpc.thrust_min[0] - 1e-9) and np.all(du <= mpc.thrust_max[0] + 1e-9)
    Hr = H + 1e-12 * np.abs(np.diag(H)).max() * np.eye(n)
    assert np.all(np.linalg.eigvalsh(Hr) > 0)
    free = (du > mpc.thrust_min[0] + 1e-6) & (du < mpc.thrust_max[0] - 1e-6)
    grad = Hr @ du + g  # stationary in the free directions
    assert np.abs(grad[free]).max() < 1e-6 * np.abs(Hr).max()


@pytest.mark.parametrize("across", [0.0, 6000.0])
def test_the_riccati_minimiser_is_the_condensed_one(model: VehicleModel, across: float) -> None:
    """Without constraint rows, the Riccati recursion's thrust and state changes are the
    condensed problem's Cholesky step, ``k0 + K e0`` and ``Phi e0 + Gamma du + c``; where a
    bound binds, the step falls back to the condensed QP.  With the across weight too (its
    north-east entry in the C recursion's stage weights)."""
    mpc = NonlinearMPC(model, Reference.hold([1.0, 0.5, 0.2, 0.0, 0.0, 0.3]), intervals=12,
                       weights={"across": across})  # fmt: skip
    if not mpc._kernel.is_compiled:
        pytest.skip("no C compiler")
    mpc.reset()  # no bound bound at a last QP
    rng = np.random.default_rng(3)
    N, m = mpc.options.intervals, mpc.n_thrusters
    X = 0.1 * rng.standard_normal((N + 1, 12))
    X[:, 5] += 2 * np.pi  # the iterate a turn away from the reference: the same unwrapping
    U = rng.standard_normal((N, m))
    ref_X, ref_U = 0.1 * rng.standard_normal((N + 1, 12)), 0.5 * rng.standard_normal((N, m))
    ref_X[:, 5] += np.linspace(0.0, 2.5, N + 1)  # a turning reference: Q's blocks differ
    numbers = np.array(mpc.euler.numbers)
    mpc._u_prev = rng.standard_normal(m)
    bounds = mpc._lbx_all, mpc._ubx_all
    try:
        fast = mpc._subproblem(X, U, ref_X, ref_U, numbers)
        assert "riccati" in fast and fast["finite"]
        full = mpc._condense(X, U, ref_X, ref_U, numbers)
        lin = full["lin"]
        for scale in (0.0, 0.01):
            e0 = scale * rng.standard_normal(12)
            du, ok = mpc._qp_step(fast, U, e0)
            want = full["k0"] + full["K"] @ e0
            assert ok and fast["full"] is None  # no bound binds: no condensing
            assert np.allclose(du, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
            dx = mpc._state_change(fast, e0, du)
            want_dx = lin["Phi"] @ e0 + lin["Gam"] @ du + lin["c"]
            assert np.allclose(dx, want_dx, rtol=1e-9, atol=1e-9 * np.abs(want_dx).max())
        # bounds 1 N around the iterate bind: the condensed QP's solution, within them
        mpc._lbx_all, mpc._ubx_all = U.reshape(-1) - 1.0, U.reshape(-1) + 1.0
        e0 = 0.05 * rng.standard_normal(12)
        du, ok = mpc._qp_step(fast, U, e0)
        ref_du, ref_ok = mpc._qp_step(full, U, e0)
        assert ok and ref_ok and fast["full"] is not None
        assert np.abs(du).max() <= 1.0 + 1e-9 and np.isclose(np.abs(du).max(), 1.0)
        assert np.allclose(du, ref_du, atol=1e-9)
        assert np.allclose(mpc._state_change(fast, e0, du),
                           lin["Phi"] @ e0 + lin["Gam"] @ du + lin["c"], atol=1e-9)  # fmt: skip
    finally:
        mpc._lbx_all, mpc._ubx_all = bounds
        mpc.reset()


def test_the_rollout_without_jacobians_is_the_intervals_next_state(model: VehicleModel) -> None:
    """``_simulate``'s states (the Jacobian-free twin of the interval, one C loop) are the
    linearisation's next states chained, bit for bit, compiled or interpreted."""
    rng = np.random.default_rng(4)
    x0, U = 0.3 * rng.standard_normal(12), 20 * rng.standard_normal((7, 4))
    ref = Reference.hold([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    for compiled in (True, False):
        ctl = NonlinearMPC(model, ref, intervals=7, horizon=1.4, compiled=compiled)
        numbers, h = np.array(ctl.euler.numbers), ctl.options.interval
        want = np.empty((8, 12))
        want[0] = x0
        for k in range(7):  # the interval with its Jacobians, one at a time
            want[k + 1] = ctl._kernel(want[k : k + 1], U[k : k + 1], h, numbers)[0][0]
        assert np.array_equal(ctl._simulate(x0, U, numbers), want), compiled


def test_the_held_heading_turns_into_a_current_at_3_sd_and_back_below_2(
    model: VehicleModel,
) -> None:
    """At rest the current's estimate grows less certain (its random walk, weak evidence):
    with one threshold at three standard deviations the held heading turned back to the
    target's as the estimate's speed crossed it, a jump of the reference by up to 180 deg
    (seen on a plant with only the thrust lag unlike the model, in a 0.045 m/s current:
    0.039 m/s against three sd of 0.040). Having turned into the current it now turns
    back only within two; a new established current is followed, and ``reset`` forgets.
    The distance from still water counts each component in its own standard deviation
    (hypot(c_n / sd_n, c_e / sd_e))."""
    ctl = NonlinearMPC(model, Reference.hold([0.0, 0.0, 0.0, 0.0, 0.0, 0.3]), intervals=10,
                       current_filter=0.0)  # fmt: skip
    x = np.zeros(12)
    c = np.array([0.05, 0.0, 0.0])

    def faced(controller: NonlinearMPC) -> np.ndarray:
        current = controller.heading_current
        assert current is not None
        return current

    def held_yaw() -> float:
        return float(ctl.reference.held_pose(ctl.heading_current, threshold=0.0)[5])

    doubt = [0.018, 0.018, 0.0]  # 0.05 m/s is 2.8 sd from still water, 0.04 m/s 2.2
    ctl.control(0.0, x, c, doubt)
    assert np.array_equal(faced(ctl), np.zeros(3))
    assert held_yaw() == pytest.approx(0.3)
    ctl.control(0.1, x, c, [0.005, 0.005, 0.0])  # established: faces it
    assert np.array_equal(faced(ctl), c)
    assert np.cos(held_yaw() - heading_into_current(c)) == pytest.approx(1.0)
    ctl.control(0.2, x, 0.8 * c, doubt)  # between two and three sd: keeps facing it
    assert np.array_equal(faced(ctl), 0.8 * c)
    assert np.cos(held_yaw() - heading_into_current(c)) == pytest.approx(1.0)
    ctl.control(0.3, x, 0.8 * c, [0.025, 0.025, 0.0])  # 1.6 sd, within two: the target's
    assert np.array_equal(faced(ctl), np.zeros(3))
    assert held_yaw() == pytest.approx(0.3)
    turned = np.array([0.0, 0.06, 0.0])
    ctl.control(0.4, x, turned, [0.005, 0.005, 0.0])  # a new established current: followed
    assert np.array_equal(faced(ctl), turned)
    below = NonlinearMPC(model, Reference.hold([0.0, 0.0, 0.0, 0.0, 0.0, 0.3],
                                               current_threshold=0.1), intervals=10,
                         current_filter=0.0)  # fmt: skip
    below.control(0.0, x, c, [0.001, 0.001, 0.0])  # certain, but under the reference's threshold
    assert np.array_equal(faced(below), np.zeros(3))
    ctl.reset()
    assert ctl.heading_current is None
    ctl.control(0.0, x, 0.8 * c, doubt)  # not facing after a reset: three sd again
    assert np.array_equal(faced(ctl), np.zeros(3))


def test_the_held_heading_counts_each_current_component_in_its_own_sd(
    model: VehicleModel,
) -> None:
    """Three standard deviations from still water is hypot(c_n / sd_n, c_e / sd_e) > 3,
    not a speed above three times hypot(sd_n, sd_e) (before 2026-12-25: 3 sqrt(2) = 4.2
    sd of each component). Seen in the Monte Carlo (plant 59, bench_mpc.py
    --estimator-learns numbers,lag): a 0.031 m/s current estimated within 1 mm/s, each
    component's sd 10 mm/s, was held sideways to the end and pushed the hull 0.35 m off.
    A current known along one axis is a current, whatever the doubt across it."""
    ref = Reference.hold([0.0, 0.0, 0.0, 0.0, 0.0, 0.3], current_threshold=0.01)
    x = np.zeros(12)
    cases = [
        ([0.031, 0.0, 0.0], [0.0103, 0.0103, 0.0], True),  # 3.01 sd
        ([0.022, 0.022, 0.0], [0.0103, 0.0103, 0.0], True),  # 3.02 sd, the same speed
        ([0.030, 0.0, 0.0], [0.0103, 0.0103, 0.0], False),  # 2.91 sd
        ([0.030, 0.0, 0.0], [0.005, 0.05, 0.0], True),  # 6 sd along north
        ([0.0, 0.030, 0.0], [0.005, 0.05, 0.0], False),  # 0.6 sd along east
        ([0.030, 0.0, 0.0], [0.0, 0.05, 0.0], True),  # north known exactly
        ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], False),  # still water known exactly
        ([0.0, 0.050, 0.0], [np.nan, np.nan, 0.0], False),  # a broken spread: unknown
        ([0.0, 0.050, 0.0], [0.005, np.inf, 0.0], False),  # east not known at all
        ([0.0, 0.050, 0.0], [0.005], False),  # east not given: not known
        ([0.050, 0.0, 0.0], [0.005], True),  # north given and 10 sd from still water
        ([0.0, -0.050, 0.0], [-0.005, -0.005, 0.0], True),  # a negative sd: its magnitude
    ]
    anywhere = Reference.hold([0.0, 0.0, 0.0, 0.0, 0.0, 0.3], current_threshold=0.0)
    for current, std, facing in cases:
        # the still-water case with no speed threshold: the spread alone decides
        reference = anywhere if not any(current) else ref
        ctl = NonlinearMPC(model, reference, intervals=10, current_filter=0.0)
        ctl.control(0.0, x, np.array(current), std)
        held = ctl.heading_current
        assert held is not None
        assert bool(np.any(held != 0.0)) is facing, (current, std)


def test_the_held_heading_s_speed_threshold_has_the_same_hysteresis(
    model: VehicleModel,
) -> None:
    """With no doubt about the current, the reference's ``current_threshold`` (default
    DEFAULT_CURRENT_THRESHOLD, 0.04 m/s) decides: a held heading turns into a current above
    it and back only below two thirds of it (HEADING_RELEASE_SIGMAS / HEADING_ACCEPT_SIGMAS),
    so an estimate hovering about the threshold does not swing the reference back and forth.
    The reference the controller tracks takes its decision as it is: before 2026-12-25 the
    reference checked the speed against the whole threshold again, so within the band the
    controller "faced" the water while the yaw it tracked went back to the target's."""
    assert DEFAULT_CURRENT_THRESHOLD == 0.04
    ctl = NonlinearMPC(model, Reference.hold([0.0, 0.0, 0.0, 0.0, 0.0, 0.3]), intervals=10,
                       current_filter=0.0)  # fmt: skip
    x, sure = np.zeros(12), np.zeros(3)
    east = np.array([0.0, 1.0, 0.0])
    steps = [(0.035, False), (0.041, True), (0.035, True), (0.027, True), (0.026, False),
             (0.035, False), (0.041, True)]  # fmt: skip
    for k, (speed, facing) in enumerate(steps):
        ctl.prepare(0.1 * k, speed * east, sure)
        prepared = ctl._prepared
        assert prepared is not None
        tracked = prepared["ref_X"][-1, 5]  # the horizon's last node: the turn is done
        want = heading_into_current(east) if facing else 0.3
        assert np.cos(tracked - want) == pytest.approx(1.0), (k, speed)
        ctl.feedback(x)
        current = ctl.heading_current
        assert current is not None
        assert bool(np.any(current != 0.0)) is facing, (k, speed)


def test_the_held_heading_is_decided_on_the_estimate_as_it_arrives(model: VehicleModel) -> None:
    """The estimator's statement decides: its estimate against its spread, not the NMPC's
    5 s filtered current against that spread.  A transit leaves a spurious 0.06 m/s
    estimate, doubted (2 sd); at rest it falls to 13 mm/s, still 2 sd, as the spread
    shrinks.  The filtered current lags at about 30 mm/s, 4.5 of the new spreads from
    still water: before 2026-12-25 the hull turned into still water there (seen on
    ``test_closed_loop.py``'s seed 3, default sensors, 3.2 deg off over 30-40 s).  The
    model takes the filtered current all the same, and a current the estimator is sure of
    is faced in the filtered current's direction."""
    ref = Reference.hold([0.0, 0.0, 0.0, 0.0, 0.0, 0.3], current_threshold=0.01)
    ctl = NonlinearMPC(model, ref, intervals=10, current_filter=5.0)
    x, north = np.zeros(12), np.array([1.0, 0.0, 0.0])
    for k in range(30):  # 3 s of the transit's doubted current
        ctl.prepare(0.1 * k, 0.06 * north, [0.03, 0.03, 0.0])
        ctl.feedback(x)
    for k in range(30, 40):  # at rest: 13 mm/s, 2 sd
        ctl.prepare(0.1 * k, 0.013 * north, [0.0065, 0.0065, 0.0])
        ctl.feedback(x)
        held = ctl.heading_current
        assert held is not None and not np.any(held != 0.0), k
    filtered = ctl._current
    assert filtered is not None and filtered[0] / 0.0065 > 4.0  # what decided before
    ctl.prepare(4.0, 0.05 * north, [0.005, 0.005, 0.0])  # sure of 0.05 m/s: faces it
    ctl.feedback(x)
    held = ctl.heading_current
    assert held is not None
    np.testing.assert_array_equal(
        held, filtered + (1 - np.exp(-0.1 / 5.0)) * (0.05 * north - filtered)
    )


def test_set_params_steers_as_the_controller_of_that_vehicle(model: VehicleModel) -> None:
    """Two paths to one controller: a controller of the model told another vehicle's p
    (``set_params``: its numbers derived again, nothing rebuilt) returns the thrusts of a
    controller built on that vehicle; ``reset`` keeps them, the model's own p puts its
    numbers back."""
    from uv_casadi import VehicleParams
    from uv_casadi.model.vector import parameter_layout

    layout = parameter_layout(4)
    p = np.array(model.p, dtype=float)
    p[layout.indices(["hydrodynamics.added_mass"])] *= 1.2
    p[layout.indices(["hydrostatics.r_b[2]"])] *= 0.8
    p[layout.indices(["thrusters.gain"])] *= [1.05, 0.95, 1.0, 1.02]
    other = build_model(VehicleParams.from_vector(p, like=model.params), terms="full")
    ref = Reference.hold([1.0, 0.5, 0.2, 0.0, 0.0, 0.3])
    x = np.zeros(12)
    x[6] = 0.2
    current = np.array([0.05, -0.1, 0.0])
    told = NonlinearMPC(model, ref, intervals=12)
    told.set_params(p)
    built = NonlinearMPC(other, ref, intervals=12)
    own = NonlinearMPC(model, ref, intervals=12)
    a, b, c = (ctl.control(0.0, x, current).thrust for ctl in (told, built, own))
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)
    assert np.abs(a - c).max() > 1e-3  # the numbers matter
    told.reset()
    np.testing.assert_array_equal(told.params, p)
    np.testing.assert_allclose(told.control(0.0, x, current).thrust, b, rtol=1e-9, atol=1e-9)
    told.set_params(model.p)
    told.reset()
    np.testing.assert_allclose(told.control(0.0, x, current).thrust, c, rtol=1e-9, atol=1e-9)


def test_set_params_keeps_the_structure(mpc: NonlinearMPC) -> None:
    from uv_casadi.model.vector import parameter_layout

    p = np.array(mpc.model.p, dtype=float)
    with pytest.raises(InputError) as err:
        mpc.set_params(p[:-1])
    assert err.value.argument == "p"
    lagged = p.copy()
    lagged[parameter_layout(4).index("thrusters.time_constant")] = 0.1
    with pytest.raises(InputError) as err:
        mpc.set_params(lagged)
    assert err.value.argument == "p" and "structure" in str(err.value)
    assert "thrusters.time_constant is 0.1" in str(err.value)
    bad = p.copy()
    bad[0] = np.nan
    with pytest.raises(InputError):
        mpc.set_params(bad)
    no_inertia = p.copy()  # an infinite inverse mass matrix (K_p is 0 in the paper's model)
    no_inertia[parameter_layout(4).index("rigid_body.Ixx")] = 0.0
    with pytest.raises(InputError) as err:
        mpc.set_params(no_inertia)
    assert "not finite" in str(err.value)
    np.testing.assert_array_equal(mpc.params, p)  # refused: the numbers as they were
