"""Tests for quartercar_analysis.loop (closed-loop characteristics of C*G).

References used:
  * the report's Table 1 plant and its PID-Tuner table (rise / settling /
    overshoot), eq. 19 denominator and its section 4.5 parameter sets;
  * independent computations done here with numpy / scipy only: the static
    deflection from the stiffness matrix, the frequency response from the
    2x2 dynamic-stiffness matrix, closed-loop poles from numpy.roots of the
    characteristic polynomial, and a hand-written stepinfo on a
    scipy.signal.step response.
"""

import json
import math

import control as ct
import numpy as np
import pytest
from scipy import signal
from scipy.optimize import brentq

from quartercar_analysis.loop import (
    TABLE1_PLANT,
    force_to_body_tf,
    loop_characteristics,
    pid_controller_tf,
    plant_polynomials,
)

# the report's section 4.5 plants: Mu 90 kg, kt 170000 N/m, ct 900 N s/m
SEC45_KS18000 = dict(TABLE1_PLANT, unsprung_mass=90.0, tire_stiffness=170000.0,
                     tire_damping=900.0)
SEC45_KS1800 = dict(SEC45_KS18000, suspension_stiffness=1800.0)

# (name, kp, ki, kd, report rise [s], report settling [s], report overshoot [%])
REPORT_TABLE = [
    ("PI", 2044.0, 29116.0, 0.0, 1.07, 2.78, 0.944),
    ("PID", 2044.0, 29116.0, 500.0, 1.35, 2.42, 0.0),
    ("PI sine case", 2021.0, 29600.0, 0.0, 1.06, 2.78, 1.12),
    ("PID sine case", 2021.0, 29600.0, 500.0, 1.32, 2.36, 0.0),
]
REPORT_P_ROW = (2044.0, 0.132, 2.17, 55.4)


def _matrices(p):
    m = np.diag([p["sprung_mass"], p["unsprung_mass"]])
    ks, cs = p["suspension_stiffness"], p["suspension_damping"]
    kt, ctire = p["tire_stiffness"], p["tire_damping"]
    k = np.array([[ks, -ks], [-ks, ks + kt]])
    c = np.array([[cs, -cs], [-cs, cs + ctire]])
    return m, c, k


FORCE_DIRECTION = np.array([1.0, -1.0])  # +F on the body, -F on the wheel


# --------------------------------------------------------------------------
# G(s) = X1/F
# --------------------------------------------------------------------------
def test_denominator_matches_report_eq19():
    g = force_to_body_tf(TABLE1_PLANT)
    den = np.asarray(g.den[0][0], float)
    np.testing.assert_allclose(den, 300 * 50 * np.array([1, 44, 4084, 15360, 216000]),
                               rtol=1e-12)


def test_numerator_is_mu_s2_plus_ct_s_plus_kt():
    g = force_to_body_tf(TABLE1_PLANT)
    np.testing.assert_allclose(np.asarray(g.num[0][0], float), [50.0, 800.0, 180000.0])


@pytest.mark.parametrize("plant", [TABLE1_PLANT, SEC45_KS18000, SEC45_KS1800])
def test_dc_gain_is_static_deflection(plant):
    # static equilibrium K x = F (1, -1): only the suspension spring deflects
    _, _, k = _matrices(plant)
    x_static = np.linalg.solve(k, FORCE_DIRECTION)
    dc = float(ct.dcgain(force_to_body_tf(plant)))
    assert dc == pytest.approx(x_static[0], rel=1e-12)
    assert dc == pytest.approx(1.0 / plant["suspension_stiffness"], rel=1e-12)


@pytest.mark.parametrize("w", [0.5, 7.0, 45.0, 300.0])
def test_frequency_response_matches_dynamic_stiffness_solve(w):
    m, c, k = _matrices(TABLE1_PLANT)
    x = np.linalg.solve(-w**2 * m + 1j * w * c + k, FORCE_DIRECTION)
    g = force_to_body_tf(TABLE1_PLANT)
    assert complex(g(1j * w)) == pytest.approx(x[0], rel=1e-10)


# --------------------------------------------------------------------------
# the report's PID-Tuner table
# --------------------------------------------------------------------------
@pytest.mark.parametrize("sample_time", [None, 1e-3], ids=["continuous", "zoh_1ms"])
@pytest.mark.parametrize("name,kp,ki,kd,rise,settle,overshoot", REPORT_TABLE,
                         ids=[r[0] for r in REPORT_TABLE])
def test_reproduces_report_table(name, kp, ki, kd, rise, settle, overshoot, sample_time):
    r = loop_characteristics(TABLE1_PLANT, kp, ki, kd, sample_time=sample_time)
    assert r["closed_loop_stable"] is True
    assert r["rise_time_s"] == pytest.approx(rise, rel=0.05)
    assert r["settling_time_s"] == pytest.approx(settle, rel=0.05)
    assert abs(r["overshoot_pct"] - overshoot) <= 1.0
    assert r["steady_state_value"] == pytest.approx(1.0, abs=1e-6)


def test_pinned_figures_continuous_parallel_ideal_derivative():
    """Our numbers (the ones quoted in LOOP.md)."""
    pi = loop_characteristics(TABLE1_PLANT, 2044, 29116)
    assert pi["rise_time_s"] == pytest.approx(1.0895, abs=2e-3)
    assert pi["settling_time_s"] == pytest.approx(2.7832, abs=2e-3)
    assert pi["overshoot_pct"] == pytest.approx(0.565, abs=0.01)
    assert pi["gain_margin_db"] == pytest.approx(8.21, abs=0.02)
    assert pi["phase_margin_deg"] == pytest.approx(90.0, abs=0.1)
    assert pi["bandwidth_hz"] == pytest.approx(0.271, abs=2e-3)

    pid = loop_characteristics(TABLE1_PLANT, 2044, 29116, 500)
    assert pid["rise_time_s"] == pytest.approx(1.345, abs=2e-3)
    assert pid["settling_time_s"] == pytest.approx(2.436, abs=2e-3)
    assert pid["overshoot_pct"] == pytest.approx(0.0, abs=1e-3)
    assert pid["gain_margin_db"] is None          # phase never reaches -180 deg
    assert pid["phase_crossover_rad_s"] is None


def test_simulink_default_filter_also_matches():
    # Simulink PID block default N = 100 rad/s (only matters with a D term):
    # within 1.5 % of the report too, though the ideal derivative is closer
    for name, kp, ki, kd, rise, settle, _overshoot in REPORT_TABLE:
        if kd == 0:
            continue
        r = loop_characteristics(TABLE1_PLANT, kp, ki, kd, N=100.0)
        ideal = loop_characteristics(TABLE1_PLANT, kp, ki, kd)
        assert r["rise_time_s"] == pytest.approx(rise, rel=0.015), name
        assert r["settling_time_s"] == pytest.approx(settle, rel=0.015), name
        assert abs(ideal["settling_time_s"] - settle) < abs(r["settling_time_s"] - settle)
        assert abs(ideal["rise_time_s"] - rise) < abs(r["rise_time_s"] - rise)


def test_ideal_form_does_not_reproduce_report():
    # Kp (1 + Ki/s) with Ki = 29116 is an unstable loop: the gains are parallel-form
    r = loop_characteristics(TABLE1_PLANT, 2044, 29116, form="ideal")
    assert r["closed_loop_stable"] is False
    assert r["rise_time_s"] is None


def test_p_only_row_does_not_fit_the_physical_x1_loop():
    kp, rise, settle, overshoot = REPORT_P_ROW
    r = loop_characteristics(TABLE1_PLANT, kp)
    # P-only loop on G keeps an offset: final value kp/(ks+kp), not 1
    assert r["steady_state_value"] == pytest.approx(kp / (18000.0 + kp), rel=1e-9)
    assert r["rise_time_s"] == pytest.approx(0.156, abs=1e-3)
    assert r["settling_time_s"] == pytest.approx(2.178, abs=2e-3)
    assert r["overshoot_pct"] == pytest.approx(50.44, abs=0.05)
    # rise +18 % and overshoot -5 pp: the report's P row is not this loop (it is its own, below)
    assert r["rise_time_s"] / rise - 1 > 0.15
    assert overshoot - r["overshoot_pct"] > 4.5


# --------------------------------------------------------------------------
# the report's own loop: +F on both masses (eqs. 8-13), measuring x1 - x2
# --------------------------------------------------------------------------
def _report_deflection_polynomials(p):
    """(X1 - X2)/F of eqs. 12-13, expanded here by hand from eqs. 17-18.

    Eq. 17: X1/F = (Mu s^2 + (2 cs + ct) s + 2 ks + kt) / D; eq. 18: X2/F = (Mb s^2 + 2 cs s + 2 ks) / D;
    D = Mb Mu s^4 + (cs Mb + ct Mb + cs Mu) s^3 + (ks Mb + kt Mb + ks Mu + cs ct) s^2 + (cs kt + ct ks) s + ks kt
    (the report's eq. 17 denominator, term by term). Their difference is ((Mu - Mb) s^2 + ct s + kt) / D.
    """
    mb, mu = p["sprung_mass"], p["unsprung_mass"]
    ks, cs, kt, ctire = (p["suspension_stiffness"], p["suspension_damping"], p["tire_stiffness"],
                         p["tire_damping"])
    eq17 = [mu, 2 * cs + ctire, 2 * ks + kt]
    eq18 = [mb, 2 * cs, 2 * ks]
    den = [mb * mu, cs * mb + ctire * mb + cs * mu, ks * mb + kt * mb + ks * mu + cs * ctire,
           cs * kt + ctire * ks, ks * kt]
    return eq17, eq18, np.subtract(eq17, eq18), den


def _stepinfo(t, y):
    """MATLAB stepinfo on a sampled response, written out: rise 10-90 %, settling +-2 %, overshoot."""
    final = y[-1]
    rise = t[np.argmax(y >= 0.9 * final)] - t[np.argmax(y >= 0.1 * final)]
    outside = np.flatnonzero(np.abs(y - final) > 0.02 * abs(final))
    return rise, t[outside[-1] + 1], max(0.0, (y.max() - final) / final * 100.0)


# (label, kp, ki, kd, rise s, settling s, overshoot %): the report's five PID Tuner rows
REPORT_ROWS = [("P", *REPORT_P_ROW[:1], 0.0, 0.0, *REPORT_P_ROW[1:]), *[(r[0], *r[1:]) for r in REPORT_TABLE]]


def test_report_plant_form_is_eqs_17_and_18():
    eq17, eq18, deflection, den = _report_deflection_polynomials(TABLE1_PLANT)
    for measurement, num in (("body_displacement", eq17), ("suspension_deflection", deflection)):
        got_num, got_den = plant_polynomials(TABLE1_PLANT, measurement, "report")
        np.testing.assert_allclose(got_num, num, rtol=1e-12)
        np.testing.assert_allclose(got_den, den, rtol=1e-12)
    # the report's eq. 19: X1/F = (s^2 + 64 s + 4320) / (300 (s^4 + 44 s^3 + 4084 s^2 + 15360 s + 216000))
    np.testing.assert_allclose(np.divide(eq17, eq17[0]), [1, 64, 4320])
    np.testing.assert_allclose(np.divide(den, den[0]), [1, 44, 4084, 15360, 216000])
    # the physical form's deflection: (Mb + Mu) s^2 + ct s + kt over the same D
    np.testing.assert_allclose(plant_polynomials(TABLE1_PLANT, "suspension_deflection")[0], [350, 800, 180000])


@pytest.mark.parametrize("label,kp,ki,kd,rise,settle,overshoot", REPORT_ROWS, ids=[r[0] for r in REPORT_ROWS])
def test_report_loop_reproduces_all_five_rows(label, kp, ki, kd, rise, settle, overshoot):
    """Unity feedback on the hand-derived (X1 - X2)/F, stepped by scipy, read by a hand-written stepinfo."""
    _, _, num, den = _report_deflection_polynomials(TABLE1_PLANT)
    nc, dc = ([kd, kp, ki], [1.0, 0.0]) if ki or kd else ([kp], [1.0])
    open_num, open_den = np.polymul(nc, num), np.polymul(dc, den)
    t = np.linspace(0.0, 20.0, 200_001)
    _, y = signal.step(signal.lti(open_num, np.polyadd(open_den, open_num)), T=t)
    ref_rise, ref_settle, ref_overshoot = _stepinfo(t, y)
    # the independent computation reproduces the report's row ...
    assert ref_rise == pytest.approx(rise, rel=0.02)
    assert ref_settle == pytest.approx(settle, rel=0.02)
    assert abs(ref_overshoot - overshoot) <= 0.5
    # ... and loop_characteristics computes the same loop
    r = loop_characteristics(TABLE1_PLANT, kp, ki, kd, measurement="suspension_deflection", plant_form="report")
    assert r["rise_time_s"] == pytest.approx(ref_rise, abs=2e-4)
    assert r["settling_time_s"] == pytest.approx(ref_settle, abs=2e-4)
    assert r["overshoot_pct"] == pytest.approx(ref_overshoot, abs=1e-3)


def test_report_rows_fit_the_report_loop_and_not_the_physical_x1_loop():
    """The P row separates the readings: within 0.5 pp only on the report's own loop."""
    p = loop_characteristics(TABLE1_PLANT, 2044.0, measurement="suspension_deflection", plant_form="report")
    assert p["overshoot_pct"] == pytest.approx(55.75, abs=0.01)
    assert p["rise_time_s"] == pytest.approx(0.1321, abs=2e-4)
    physical = loop_characteristics(TABLE1_PLANT, 2044.0)
    assert abs(physical["overshoot_pct"] - 55.4) > 4.5


def test_unknown_plant_form_and_measurement_are_refused():
    with pytest.raises(ValueError, match="plant_form"):
        plant_polynomials(TABLE1_PLANT, plant_form="mirror")
    with pytest.raises(ValueError, match="measurement"):
        loop_characteristics(TABLE1_PLANT, 2044.0, measurement="x2")


# --------------------------------------------------------------------------
# independent checks of the loop computations
# --------------------------------------------------------------------------
def _char_poly(plant, kp, ki, kd, N=None):
    g = force_to_body_tf(plant)
    ng, dg = np.asarray(g.num[0][0], float), np.asarray(g.den[0][0], float)
    # C = (kd s^2 + kp s + ki)/s, or with filter N: parallel form over s (s+N)
    if ki == 0 and kd == 0:
        nc, dc = np.array([kp], float), np.array([1.0])
    elif N is None:
        nc, dc = np.array([kd, kp, ki]), np.array([1.0, 0.0])
    else:
        nc = np.polyadd(np.polymul([kp, ki], [1.0, N]), [kd * N, 0.0, 0.0])
        dc = np.array([1.0, N, 0.0])
    return np.polyadd(np.polymul(dc, dg), np.polymul(nc, ng)), np.polymul(nc, ng)


def _sorted(z):
    z = np.asarray(z, complex)
    return z[np.lexsort((z.imag, z.real))]


@pytest.mark.parametrize("kp,ki,kd,N", [
    (2044, 29116, 0, None), (2044, 29116, 500, None), (2021, 29600, 500, 100.0),
])
def test_closed_loop_poles_are_roots_of_1_plus_cg(kp, ki, kd, N):
    r = loop_characteristics(TABLE1_PLANT, kp, ki, kd, N=N)
    ours = _sorted([complex(a, b) for a, b in r["closed_loop_poles"]])
    char, _ = _char_poly(TABLE1_PLANT, kp, ki, kd, N)
    np.testing.assert_allclose(ours, _sorted(np.roots(char)), rtol=1e-7, atol=1e-7)


def _manual_stepinfo(t, y, yfinal):
    """MATLAB stepinfo definitions, with linear interpolation between samples."""
    def first_crossing(level):
        i = int(np.argmax(y >= level))
        return t[i - 1] + (level - y[i - 1]) * (t[i] - t[i - 1]) / (y[i] - y[i - 1])
    rise = first_crossing(0.9 * yfinal) - first_crossing(0.1 * yfinal)
    outside = np.nonzero(np.abs(y - yfinal) > 0.02 * abs(yfinal))[0]
    settle = t[outside[-1] + 1]
    overshoot = max(0.0, 100.0 * (y.max() - yfinal) / yfinal)
    return rise, settle, overshoot


@pytest.mark.parametrize("kp,ki,kd", [(2044, 0, 0), (2044, 29116, 0), (2021, 29600, 500)])
def test_step_info_matches_scipy_step(kp, ki, kd):
    char, num = _char_poly(TABLE1_PLANT, kp, ki, kd)
    t = np.linspace(0.0, 20.0, 400001)
    t, y = signal.step(signal.lti(num, char), T=t)
    yfinal = num[-1] / char[-1]
    rise, settle, overshoot = _manual_stepinfo(t, y, yfinal)
    r = loop_characteristics(TABLE1_PLANT, kp, ki, kd)
    assert r["steady_state_value"] == pytest.approx(yfinal, rel=1e-9)
    assert r["rise_time_s"] == pytest.approx(rise, abs=2e-4)
    assert r["settling_time_s"] == pytest.approx(settle, abs=2e-4)
    assert r["overshoot_pct"] == pytest.approx(overshoot, abs=1e-3)


def test_margins_match_direct_crossover_search():
    kp, ki = 2044.0, 29116.0
    g = force_to_body_tf(TABLE1_PLANT)
    ng, dg = np.asarray(g.num[0][0], float), np.asarray(g.den[0][0], float)

    def loop(w):
        s = 1j * w
        return (kp + ki / s) * np.polyval(ng, s) / np.polyval(dg, s)

    wgc = brentq(lambda w: abs(loop(w)) - 1.0, 0.1, 5.0)
    wpc = brentq(lambda w: loop(w).imag, 5.0, 15.0)  # phase = -180 deg
    r = loop_characteristics(TABLE1_PLANT, kp, ki)
    assert r["gain_crossover_rad_s"] == pytest.approx(wgc, rel=1e-5)
    assert r["phase_crossover_rad_s"] == pytest.approx(wpc, rel=1e-5)
    assert r["phase_margin_deg"] == pytest.approx(180.0 + math.degrees(np.angle(loop(wgc))),
                                                  abs=1e-3)
    assert r["gain_margin_db"] == pytest.approx(-20.0 * math.log10(abs(loop(wpc))), abs=1e-4)


@pytest.mark.parametrize("kp,ki,kd", [(2044, 0, 0), (2044, 29116, 0), (2044, 29116, 500)])
def test_bandwidth_matches_python_control(kp, ki, kd):
    char, num = _char_poly(TABLE1_PLANT, kp, ki, kd)
    expected = float(ct.bandwidth(ct.tf(num, char))) / (2 * math.pi)
    r = loop_characteristics(TABLE1_PLANT, kp, ki, kd)
    assert r["bandwidth_hz"] == pytest.approx(expected, rel=1e-3)


def test_discrete_converges_to_continuous():
    cont = loop_characteristics(TABLE1_PLANT, 2044, 29116, 500, N=100.0)
    disc = loop_characteristics(TABLE1_PLANT, 2044, 29116, 500, N=100.0, sample_time=1e-4)
    assert disc["rise_time_s"] == pytest.approx(cont["rise_time_s"], abs=1e-3)
    assert disc["settling_time_s"] == pytest.approx(cont["settling_time_s"], abs=2e-3)
    assert disc["controller"]["sample_time_s"] == 1e-4


def test_filter_hz_and_validation():
    c_hz = pid_controller_tf(1.0, 2.0, 3.0, derivative_filter_hz=10.0)
    c_n = pid_controller_tf(1.0, 2.0, 3.0, N=2 * math.pi * 10.0)
    np.testing.assert_allclose(c_hz.num[0][0], c_n.num[0][0])
    np.testing.assert_allclose(c_hz.den[0][0], c_n.den[0][0])
    with pytest.raises(ValueError):
        pid_controller_tf(1.0, N=100.0, derivative_filter_hz=10.0)
    with pytest.raises(KeyError):
        force_to_body_tf({"sprung_mass": 300.0})


# --------------------------------------------------------------------------
# the report's section 4.5 parameter sets
# --------------------------------------------------------------------------
@pytest.mark.parametrize("kp,ki,kd", [(2044, 29116, 0), (2044, 29116, 500),
                                      (2021, 29600, 0), (2021, 29600, 500)])
def test_sec45_soft_suspension_is_unstable(kp, ki, kd):
    r = loop_characteristics(SEC45_KS1800, kp, ki, kd)
    assert r["closed_loop_stable"] is False
    for key in ("rise_time_s", "settling_time_s", "overshoot_pct", "bandwidth_hz"):
        assert r[key] is None
    json.dumps(r, allow_nan=False)  # JSON-friendly, no NaN
    unstable = [complex(a, b) for a, b in r["closed_loop_poles"] if a > 0]
    assert len(unstable) == 2


def test_sec45_soft_suspension_pi_poles():
    r = loop_characteristics(SEC45_KS1800, 2044, 29116)
    top = max((complex(a, b) for a, b in r["closed_loop_poles"]), key=lambda z: z.real)
    assert top.real == pytest.approx(0.626, abs=0.005)
    assert abs(top.imag) == pytest.approx(4.298, abs=0.005)
    # PID moves the pair towards, but not past, the imaginary axis
    r = loop_characteristics(SEC45_KS1800, 2044, 29116, 500)
    top = max((complex(a, b) for a, b in r["closed_loop_poles"]), key=lambda z: z.real)
    assert top.real == pytest.approx(0.272, abs=0.005)
    assert abs(top.imag) == pytest.approx(3.977, abs=0.005)
    # the P-only loop on the soft plant is stable
    assert loop_characteristics(SEC45_KS1800, 2044)["closed_loop_stable"] is True


def test_sec45_stiff_suspension_against_report():
    # report sec. 4.5: P 0.135/2.21/53.7, PI 1.07/2.83/1.71, PID 1.24/2.25/0.998
    pi = loop_characteristics(SEC45_KS18000, 2044, 29116)
    assert pi["rise_time_s"] == pytest.approx(1.07, rel=0.05)
    assert pi["settling_time_s"] == pytest.approx(2.83, rel=0.05)
    assert pi["overshoot_pct"] == pytest.approx(0.658, abs=0.01)   # report 1.71
    pid = loop_characteristics(SEC45_KS18000, 2044, 29116, 500)
    assert pid["rise_time_s"] == pytest.approx(1.341, abs=2e-3)     # report 1.24 (+8 %)
    assert pid["settling_time_s"] == pytest.approx(2.436, abs=2e-3)  # report 2.25 (+8 %)
    p = loop_characteristics(SEC45_KS18000, 2044)
    assert p["overshoot_pct"] == pytest.approx(50.72, abs=0.05)     # report 53.7


def test_output_is_json_friendly():
    r = loop_characteristics(TABLE1_PLANT, 2044, 29116, 500, sample_time=1e-3)
    text = json.dumps(r, allow_nan=False)
    back = json.loads(text)
    assert isinstance(back["closed_loop_stable"], bool)
    assert all(len(p) == 2 for p in back["closed_loop_poles"])
