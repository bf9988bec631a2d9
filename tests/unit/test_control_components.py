"""Each component of the paper's controller against an analytic fact."""

import ast
import math
import subprocess
import sys

import numpy as np
import pytest

from tests.helpers import ROOT
from usv_mav.common.units import deg_to_rad, wrap_pi
from usv_mav.autopilot.presets import load_vehicle
from usv_mav.control import observer, rbf, reference, robust, saturation, shunting, tlc, vbac

K, T, ALPHA = 0.4, 0.6, 1.0
U_MAX = deg_to_rad(35.0)


# -- shunting filter (10) -----------------------------------------------------------------------------
@pytest.mark.parametrize("alpha", [-3.0, -0.4, 0.0, 0.25, 2.0])
def test_shunting_equilibrium_is_alpha_for_paper_gains(alpha):
    """Eq. (10) with A = 1, B = D = 1 + f + g settles exactly on beta = alpha_u."""
    assert shunting.shunting_derivative(alpha, alpha, 1.0, 1.0) == pytest.approx(0.0, abs=1e-15)
    beta, h = 0.7, 1e-4
    for _ in range(300_000):  # 30 s of explicit Euler on the printed right-hand side
        beta += h * shunting.shunting_derivative(beta, alpha, 1.0, 1.0)
    assert beta == pytest.approx(alpha, abs=1e-9)


def test_shunting_exact_step_matches_integration_and_bandwidth():
    alpha, beta0, h = 1.5, -0.2, 0.01
    exact = shunting.shunting_step(beta0, alpha, 1.0, 1.0, h)
    beta = beta0
    for _ in range(10_000):
        beta += (h / 10_000) * shunting.shunting_derivative(beta, alpha, 1.0, 1.0)
    assert exact == pytest.approx(beta, abs=1e-7)
    lam, beq = shunting.shunting_rate_and_target(alpha, 1.0, 1.0)
    assert lam == pytest.approx(1.0 + abs(alpha)) and beq == pytest.approx(alpha)


# -- tanh saturation (12)-(13) -------------------------------------------------------------------------
def test_tanh_saturation_bounded_and_error_bound_13():
    v = np.linspace(-10 * U_MAX, 10 * U_MAX, 40001)
    g = np.array([saturation.g_tanh(x, U_MAX) for x in v])
    assert np.all(np.abs(g) < U_MAX)
    err = np.abs(np.clip(v, -U_MAX, U_MAX) - g)
    E = saturation.approx_error_bound(U_MAX)
    assert E == pytest.approx(U_MAX * (1 - math.tanh(1.0)))
    assert err.max() <= E + 1e-12
    assert abs(saturation.sat(U_MAX, U_MAX) - saturation.g_tanh(U_MAX, U_MAX)) == pytest.approx(E, rel=1e-12)
    # Slope (27): derivative of g, positive.
    for x in (-2 * U_MAX, 0.0, 0.3, 3 * U_MAX):
        num = (saturation.g_tanh(x + 1e-7, U_MAX) - saturation.g_tanh(x - 1e-7, U_MAX)) / 2e-7
        assert saturation.g_slope(x, U_MAX) == pytest.approx(num, rel=1e-6) and saturation.g_slope(x, U_MAX) > 0


def test_nussbaum_function_and_root():
    for eps in (-4.0, -1.0, 0.0, 0.5, 1.87, 3.0, 10.0):
        assert saturation.nussbaum(eps) == pytest.approx(eps * eps * math.cos(eps))
    eps0 = saturation.nussbaum_root()
    assert saturation.nussbaum(eps0) == pytest.approx(-1.0, abs=1e-9)
    assert 1.85 < eps0 < 1.9


def test_aux_system_drives_e2_to_zero_with_n_times_slope_minus_one():
    """With N(eps) varsigma = -1 the auxiliary law (26)-(28) gives e2' = -k_ue e2 (eq. 27 algebra)."""
    v, beta, beta_dot, c, k = 0.2, 0.1, 0.05, 100.0, 100.0
    vs = saturation.g_slope(v, U_MAX)
    e2 = saturation.g_tanh(v, U_MAX) - beta
    w_bar = saturation.aux_w_bar(e2, v, vs, beta_dot, k, c)
    w = (-1.0 / vs) * w_bar
    e2_dot = vs * (-c * v + w) - beta_dot
    assert e2_dot == pytest.approx(-k * e2, rel=1e-12)


# -- TLC (16)-(18) ------------------------------------------------------------------------------------
@pytest.mark.parametrize("wn,wn_dot,zeta,x2", [(0.5, 0.0, 0.707, 0.0), (0.33, 0.1, 0.707, 0.2), (2.0, -0.5, 1.2, -0.3)])
def test_tlc_feedback_places_closed_loop_17(wn, wn_dot, zeta, x2):
    """A(t) + B(t) K(t) equals A_c(t) of eq. (17) for the linearised Norrbin model."""
    A = np.array([[0.0, 1.0], [0.0, -1.0 / T - 3 * ALPHA * x2 * x2 / T]])
    B = np.array([[0.0], [K / T]])
    Krow = np.array([tlc.feedback_gains(wn, wn_dot, zeta, x2, K, T, ALPHA)])
    Ac = np.array([[0.0, 1.0], [-wn * wn, -2 * zeta * wn + wn_dot / wn]])
    np.testing.assert_allclose(A + B @ Krow, Ac, atol=1e-12)


def test_tlc_on_nominal_plant_gives_second_order_error_dynamics():
    """Nominal plant (Delta = d = 0), constant target, u = u_bar + u_lc: the course error follows
    e'' + 2 zeta wn e' + wn^2 e = 0 (eq. 17 with constant wn), checked against the analytic solution."""
    wn, zeta, e0 = 0.5, 0.707, deg_to_rad(5.0)
    x1, x2, h = -e0, 0.0, 1e-4
    t_end = 12.0
    for _ in range(int(t_end / h)):
        k_row = tlc.feedback_gains(wn, 0.0, zeta, x2, K, T, ALPHA)
        u = tlc.nominal_control(0.0, 0.0, K, T, ALPHA) + tlc.feedback_control(k_row, x1, x2)
        # exact feedback linearisation of the cubic is not in (18): only its linearisation, so keep |x2| small
        a = -(x2 + ALPHA * x2 ** 3) / T + K / T * u
        x1, x2 = x1 + h * x2, x2 + h * a
    wd = wn * math.sqrt(1 - zeta ** 2)
    analytic = -e0 * math.exp(-zeta * wn * t_end) * (math.cos(wd * t_end) + zeta * wn / wd * math.sin(wd * t_end))
    assert x1 == pytest.approx(analytic, abs=2e-4)


def test_nominal_control_inverts_norrbin():
    x2d, x2d_dot = 0.1, 0.05
    u = tlc.nominal_control(x2d, x2d_dot, K, T, ALPHA)
    assert (-(x2d + ALPHA * x2d ** 3) / T + K / T * u) == pytest.approx(x2d_dot)


@pytest.mark.parametrize("K,alpha,u", [(0.4, 1.0, 0.61), (2.11, 32.0, 0.61), (0.185, 15100.0, 0.70),
                                         (0.4, 0.0, 0.3), (0.4, 1.0, -0.61), (1.0, 1e-9, 0.1)])
def test_steady_turn_rate_solves_equation_1_at_rest(K, alpha, u):
    r = tlc.steady_turn_rate(K, alpha, u)
    assert math.isclose(r + alpha * r ** 3, K * u, rel_tol=1e-9, abs_tol=1e-15)
    assert math.copysign(1.0, r) == math.copysign(1.0, u) and abs(r) <= abs(K * u) * (1 + 1e-12)
    assert math.isclose(tlc.cubic_damping_share(K, alpha, u), alpha * r * r, rel_tol=1e-12)


def test_auto_linearization_picks_nominal_only_where_cubic_damping_dominates():
    """docs/paper-fidelity.md section 10: lanxin (alpha r_M^2 = 0.054) keeps the measured reading, the Otter
    (3.1) and the Mariner (5.7) are linearized about x2d."""
    picks = {n: vbac.linearize_nominal("auto", load_vehicle(n)) for n in ("lanxin", "otter", "mariner")}
    assert picks == {"lanxin": False, "otter": True, "mariner": True}
    assert not vbac.linearize_nominal("measured", load_vehicle("otter"))
    assert vbac.linearize_nominal("nominal", load_vehicle("lanxin"))


def test_lyapunov_p_solves_equation_8_frozen():
    for a, b in ((0.25, 0.707), (1.0, 2.0), (0.1, 0.2)):
        Ac = np.array([[0.0, 1.0], [-a, -b]])
        p11, p12, p22 = tlc.lyapunov_p(a, b)
        P = np.array([[p11, p12], [p12, p22]])
        np.testing.assert_allclose(Ac.T @ P + P @ Ac, -np.eye(2), atol=1e-12)
        assert np.all(np.linalg.eigvalsh(P) > 0)


def test_variable_bandwidth_rules():
    sw = math.pi / 18
    # Printed rule: 0.5 outside, 0.5 - |e| inside (a jump at pi/18 and back to 0.5 at zero).
    assert tlc.bandwidth_printed(0.3, 0.0, 0.5, sw)[0] == 0.5
    assert tlc.bandwidth_printed(0.1, 0.0, 0.5, sw)[0] == pytest.approx(0.4)
    assert tlc.bandwidth_printed(0.0, 0.0, 0.5, sw)[0] == 0.5
    # Continuous rule: monotone in |e|, continuous at the switch, wn_min at zero.
    es = np.linspace(0, 0.5, 501)
    wn = np.array([tlc.bandwidth_continuous(e, 0.0, 0.5, 0.5 - sw, sw)[0] for e in es])
    assert np.all(np.diff(wn) >= -1e-15) and wn[0] == pytest.approx(0.5 - sw) and wn[-1] == 0.5
    assert np.max(np.abs(np.diff(wn))) < 2e-3
    # Its derivative is d wn/d|e| * sign(e) e'.
    e, rate, dt = 0.05, 0.02, 1e-6
    w1, wd = tlc.bandwidth_continuous(e, rate, 0.5, 0.3, sw)
    w2, _ = tlc.bandwidth_continuous(e + rate * dt, rate, 0.5, 0.3, sw)
    assert wd == pytest.approx((w2 - w1) / dt, rel=1e-6)


# -- disturbance observer (19)-(20) ---------------------------------------------------------------------
def test_observer_converges_on_constant_disturbance():
    d, u, h = deg_to_rad(3.0), deg_to_rad(5.0), 1e-3
    x2, x2h, dh = 0.0, 0.0, 0.0
    for _ in range(20_000):
        a = -(x2 + ALPHA * x2 ** 3) / T + K / T * u + d
        dx2h, ddh = observer.observer_derivatives(x2h, dh, x2, u, 1.0, 30.0, K, T, ALPHA)
        x2, x2h, dh = x2 + h * a, x2h + h * dx2h, dh + h * ddh
    assert dh == pytest.approx(d, rel=1e-3)
    assert observer.observer_control(dh, K, T) == pytest.approx(T / K * d, rel=1e-3)


def test_observer_as_printed_diverges_and_repaired_is_stable():
    """x2~ = x2^ - x2 (printed) makes the error dynamics s^2 - k1 s - k2: unstable; our sign: s^2 + k1 s + k2."""
    printed = np.roots([1.0, -1.0, -30.0])
    repaired = np.roots([1.0, 1.0, 30.0])
    assert max(printed.real) > 0 and max(repaired.real) < 0


# -- RBF network (21)-(22), robust term (23)-(24) --------------------------------------------------------
def test_rbf_basis_network_output_and_scalar_weight_form():
    c = rbf.centres(5, 0.3)
    assert c[0] == pytest.approx(-0.3) and c[-1] == pytest.approx(0.3) and c[2] == pytest.approx(0.0)
    h = rbf.gaussian_basis(0.0, c, 0.1)
    assert h[2] == pytest.approx(1.0) and h[0] == pytest.approx(math.exp(-4.5))
    w = [0.1, -0.2, 0.3, 0.0, 0.5]
    assert rbf.network_control(w, h, 0.3, K, T) == pytest.approx(0.3 * T / K * float(np.dot(w, h)))
    # Euler on eq. (22) equals the scalar form used by the composed controller.
    gam, kap, step = 2.0, 0.5, 1e-3
    drives = [(0.01 * k, -0.005 * k) for k in range(7)]
    wv = list(w)
    for th3, xt in drives:
        wd = rbf.weight_derivative(wv, h, th3, xt, gam, kap)
        wv = [a + step * b for a, b in zip(wv, wd)]
    decay, g_acc = 1 - step * gam * kap, 0.0
    for th3, xt in drives:
        g_acc = decay * g_acc + step * rbf.weight_drive(th3, xt, gam)
    scalar = [decay ** len(drives) * a + g_acc * b for a, b in zip(w, h)]
    np.testing.assert_allclose(wv, scalar, rtol=1e-12, atol=1e-15)


def test_robust_term_and_its_adaptive_law():
    assert robust.smooth_sign(1.0, 1e-3) == pytest.approx(1.0) and robust.smooth_sign(-1.0, 1e-3) == pytest.approx(-1.0)
    assert robust.robust_control(2.0, 1.0, 1e-3, 0.3, K, T) == pytest.approx(0.3 * T / K * 2.0)
    # omega^' = gamma |Theta2| - gamma iota omega^ >= 0 at omega^ = 0, whatever the sign of Theta2, and leaks.
    assert robust.robust_gain_derivative(0.0, -0.5, 0.2, 0.001) == pytest.approx(0.1)
    assert robust.robust_gain_derivative(10.0, 0.0, 0.2, 0.001) == pytest.approx(-0.002)


def test_reference_prefilter_derivatives_are_consistent():
    """x1d, x2d, x2d' from 16/(s+4)^2 are a position, its rate and its acceleration (defect 2 repaired)."""
    p, q, tgt, h, wf = 0.0, 0.0, 0.2, 1e-4, 4.0
    ps, qs, accs = [], [], []
    for _ in range(20_000):
        acc = reference.prefilter_accel(p, q, tgt, wf)
        ps.append(p), qs.append(q), accs.append(acc)
        p, q = p + h * q, q + h * acc
    # Step response of wf^2/(s+wf)^2 and its two derivatives, analytically.
    for t in (0.25, 0.5, 1.0, 1.5):
        k = int(round(t / h))
        e = math.exp(-wf * t)
        assert ps[k] == pytest.approx(tgt * (1 - (1 + wf * t) * e), abs=2e-4)
        assert qs[k] == pytest.approx(tgt * wf * wf * t * e, abs=2e-4)
        assert accs[k] == pytest.approx(tgt * wf * wf * (1 - wf * t) * e, abs=2e-3)


def test_wrap_pi_range():
    for a in np.linspace(-20, 20, 4001):
        w = wrap_pi(float(a))
        assert -math.pi <= w < math.pi and math.isclose(math.cos(w), math.cos(a), abs_tol=1e-9)
    assert wrap_pi(math.pi) == -math.pi


# -- purity of the control core ------------------------------------------------------------------------
def test_control_package_imports_no_io_clock_or_mavlink():
    # (``time`` is already loaded by the interpreter itself; the AST test below covers it.)
    code = ("import sys; before = set(sys.modules); import usv_mav.control; new = set(sys.modules) - before; "
            "bad = [m for m in new if m.split('.')[0] in ('socket', 'select', 'pymavlink', 'time', 'datetime', "
            "'asyncio', 'threading', 'subprocess', 'numpy', 'yaml')]; print(','.join(sorted(bad)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == ""


def test_control_sources_have_no_forbidden_imports_or_calls():
    allowed = {"math", "typing", "__future__"}
    for path in (ROOT / "usv_mav" / "control").glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                assert all(a.name.split(".")[0] in allowed for a in node.names), path
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                assert node.module.split(".")[0] in allowed, (path, node.module)
            elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
                assert node.func.id not in ("open", "print", "input"), (path, node.func.id)
