"""Trial metrics against analytic cases."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from numpy.polynomial import Polynomial

from hsmm_study.data.pepper import RIGHT_ARM_LIMITS
from hsmm_study.sim.metrics import (
    CONTACT_METRICS,
    METRIC_NAMES,
    METRIC_UNITS,
    PLACEMENT_METRIC_UNITS,
    command_lag,
    contact_phase,
    limit_violations,
    log_dimensionless_jerk,
    sparc,
    trial_metrics,
)
from hsmm_study.sim.trial import TrialResult

MIN_JERK = Polynomial([0, 0, 0, 10, -15, 6])  # x(tau) for a unit minimum-jerk reach


def _min_jerk_path(amplitude, duration, rate_hz):
    tau = np.linspace(0.0, 1.0, int(round(duration * rate_hz)) + 1)
    return amplitude * MIN_JERK(tau)[:, None] * np.array([[1.0, 0.5, 0.0]])


def _exact_ldlj():
    # for x = A p(t/T): integral of jerk^2 = A^2/T^5 int p'''^2, v_peak = A/T max p'
    jerk = MIN_JERK.deriv(3)
    integral = (jerk**2).integ()(1.0) - (jerk**2).integ()(0.0)
    peak = MIN_JERK.deriv(1)(0.5)
    return -np.log(integral / peak**2)


@pytest.mark.parametrize("rate_hz", [30.0, 100.0, 1000.0])
def test_ldlj_of_a_minimum_jerk_reach_is_close_to_exact_at_any_rate(rate_hz):
    path = _min_jerk_path(0.3, 2.0, rate_hz)
    # finite differences lose part of the jerk at the ends: 0.14 at 30 Hz, less above
    assert log_dimensionless_jerk(path, rate_hz) == pytest.approx(_exact_ldlj(), abs=0.15)


def test_ldlj_is_independent_of_amplitude_and_duration():
    a = log_dimensionless_jerk(_min_jerk_path(0.1, 1.0, 500.0), 500.0)
    b = log_dimensionless_jerk(_min_jerk_path(0.4, 3.0, 500.0), 500.0)
    assert a == pytest.approx(b, abs=0.02)


def test_ldlj_is_lower_for_a_jerky_path():
    smooth = _min_jerk_path(0.3, 2.0, 100.0)
    jerky = smooth + 0.005 * np.sin(np.linspace(0, 60, len(smooth)))[:, None]
    assert log_dimensionless_jerk(jerky, 100.0) < log_dimensionless_jerk(smooth, 100.0) - 1.0


def test_command_lag_finds_a_planted_delay(rng):
    commands = np.cumsum(rng.normal(0.0, 0.05, (300, 4)), axis=0)
    delay = 7
    executed = np.vstack([np.repeat(commands[:1], delay, axis=0), commands[:-delay]])
    lag, rmse = command_lag(commands, executed, 100.0)
    assert lag == pytest.approx(delay / 100.0)
    assert rmse == pytest.approx(0.0, abs=1e-12)


def test_limit_violations_count_steps_and_excess():
    inside = RIGHT_ARM_LIMITS.mean(axis=1)
    commands = np.tile(inside, (10, 1))
    commands[2, 1] = RIGHT_ARM_LIMITS[1, 1] + 0.2
    commands[5, 3] = RIGHT_ARM_LIMITS[3, 0] - 0.05
    fraction, excess = limit_violations(commands)
    assert fraction == pytest.approx(0.2)
    assert excess == pytest.approx(0.2)


def test_contact_phase_is_the_longest_extended_run():
    x = np.concatenate([np.zeros(10), np.full(3, 0.5), np.zeros(5), np.full(8, 0.48), np.zeros(4)])
    wrist = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    mask = contact_phase(wrist, extension_fraction=0.8)
    np.testing.assert_array_equal(np.flatnonzero(mask), np.arange(18, 26))


def test_contact_phase_rejects_bad_shapes():
    with pytest.raises(ValueError, match="shape"):
        contact_phase(np.zeros((5, 2)))


def _fabricated_trial(robot_hand, human_x, rate_hz=10.0, hand_penetration=None,
                      self_penetration=None, interaction="handshake"):
    """A TrialResult whose human extends along body x as ``human_x`` (one frame per step)."""
    n = len(robot_hand)
    wrist = np.column_stack([human_x, np.zeros(n), np.zeros(n)])
    commands = np.tile(RIGHT_ARM_LIMITS.mean(axis=1), (n, 1))
    commands[:, 0] += np.linspace(0.0, 0.5, n) ** 2
    executed = np.vstack([commands[:1], commands[:-1]])
    return TrialResult(
        demo_id="fabricated",
        interaction=interaction,
        controller="test",
        control_rate_hz=rate_hz,
        times=np.arange(n) / rate_hz,
        frames=np.arange(n),
        commands=commands,
        executed=executed,
        robot_hand=np.asarray(robot_hand, dtype=float),
        human_hand=np.zeros((n, 3)),
        human_wrist_body=wrist,
        compute_seconds=np.full(n, 1e-4),
        physics_rate_hz=4 * rate_hz,
        executed_physics=np.repeat(executed, 4, axis=0)
        + np.linspace(0.0, 0.01, 4 * n)[:, None],
        hand_penetration=np.full(n, np.nan) if hand_penetration is None else hand_penetration,
        self_penetration=np.full(n, np.nan) if self_penetration is None else self_penetration,
    )


def test_low_pass_keeps_slow_motion_and_removes_fast_jitter():
    rate = 240.0
    path = _min_jerk_path(0.3, 2.0, rate)
    exact = log_dimensionless_jerk(path, rate)
    assert log_dimensionless_jerk(path, rate, cutoff_hz=10.0) == pytest.approx(exact, abs=0.05)
    t = np.arange(len(path)) / rate
    jittery = path + 1e-4 * np.sin(2 * np.pi * 40.0 * t)[:, None]
    assert log_dimensionless_jerk(jittery, rate) < exact - 2.0
    assert log_dimensionless_jerk(jittery, rate, cutoff_hz=10.0) == pytest.approx(exact, abs=0.05)
    with pytest.raises(ValueError, match="Nyquist"):
        log_dimensionless_jerk(path, 30.0, cutoff_hz=20.0)


def test_trial_metrics_need_the_physics_rate_path():
    human_x = np.array([0.0, 0.1, 0.2, 0.3, 0.4, 0.4, 0.4, 0.4, 0.2, 0.0])
    trial = _fabricated_trial(np.zeros((10, 3)), human_x)
    with pytest.raises(ValueError, match="executed_physics"):
        trial_metrics(dataclasses.replace(trial, executed_physics=None))


def test_trial_metrics_of_a_fabricated_trial():
    # the human is extended (x = 0.4 >= 0.8 * 0.4) at steps 4..7: the contact phase
    human_x = np.array([0.0, 0.1, 0.2, 0.3, 0.4, 0.4, 0.4, 0.4, 0.2, 0.0])
    gap = np.array([0.5, 0.4, 0.3, 0.2, 0.15, 0.05, 0.08, 0.12, 0.3, 0.5])
    robot_hand = np.column_stack([gap, np.zeros(10), np.zeros(10)])
    touch = np.full(10, np.nan)
    touch[[5, 6]] = [0.004, 0.01]  # the hands' shapes overlap at steps 5 and 6
    own = np.full(10, np.nan)
    own[8] = 0.002  # the arm touches the body once
    trial = _fabricated_trial(robot_hand, human_x, hand_penetration=touch, self_penetration=own)
    metrics = trial_metrics(trial, contact_distance=0.1, reach_feasibility=0.75)
    assert list(metrics) == [*METRIC_NAMES, "reach_feasibility"]
    assert metrics["reach_feasibility"] == 0.75
    assert metrics["distance_at_contact"] == pytest.approx(0.15)
    assert metrics["distance_min"] == pytest.approx(0.05)
    assert metrics["distance_mean"] == pytest.approx(np.mean([0.15, 0.05, 0.08, 0.12]))
    # step 5 at 10 Hz, 0.1 s after the phase's first step (4)
    assert metrics["time_to_first_contact"] == pytest.approx(0.1)
    assert metrics["time_to_first_contact_whole_trial"] == pytest.approx(0.5)
    assert metrics["contact_reached"] == metrics["contact_reached_whole_trial"] == 1.0
    assert metrics["touch_reached"] == metrics["touch_reached_whole_trial"] == 1.0
    assert metrics["time_to_first_touch"] == pytest.approx(0.1)
    assert metrics["time_to_first_touch_whole_trial"] == pytest.approx(0.5)
    assert metrics["touch_fraction"] == pytest.approx(0.5)  # 2 of the 4 contact-phase steps
    assert metrics["touch_fraction_whole_trial"] == pytest.approx(0.2)  # 2 of 10 steps
    assert metrics["hand_penetration_max"] == pytest.approx(0.01)
    assert metrics["self_collision_fraction"] == pytest.approx(0.1)
    assert metrics["self_penetration_max"] == pytest.approx(0.002)
    assert metrics["command_lag"] == pytest.approx(0.1)  # executed is one step behind
    assert metrics["compute_median_ms"] == pytest.approx(0.1)
    assert all(np.isfinite(v) for v in metrics.values())


def test_times_to_contact_exist_only_for_trials_that_reached_it():
    human_x = np.array([0.0, 0.1, 0.2, 0.3, 0.4, 0.4, 0.4, 0.4, 0.2, 0.0])
    robot_hand = np.column_stack([np.full(10, 0.3), np.zeros(10), np.zeros(10)])
    metrics = trial_metrics(_fabricated_trial(robot_hand, human_x), contact_distance=0.1)
    assert metrics["contact_reached"] == 0.0 and metrics["touch_reached"] == 0.0
    assert "time_to_first_contact" not in metrics
    assert "time_to_first_touch" not in metrics
    assert metrics["hand_penetration_max"] == 0.0 and metrics["touch_fraction"] == 0.0
    assert metrics["self_penetration_max"] == 0.0
    assert all(np.isfinite(v) for v in metrics.values())


def test_contact_outside_the_contact_phase_is_not_reached():
    # the contact phase is steps 4..7; the hands meet (and touch) only at steps 1 and 9
    human_x = np.array([0.0, 0.1, 0.2, 0.3, 0.4, 0.4, 0.4, 0.4, 0.2, 0.0])
    gap = np.array([0.5, 0.05, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.02])
    touch = np.full(10, np.nan)
    touch[[1, 9]] = 0.003
    trial = _fabricated_trial(np.column_stack([gap, np.zeros(10), np.zeros(10)]), human_x,
                              hand_penetration=touch)
    metrics = trial_metrics(trial, contact_distance=0.1)
    assert metrics["contact_reached"] == 0.0 and metrics["touch_reached"] == 0.0
    assert metrics["touch_fraction"] == 0.0
    assert "time_to_first_contact" not in metrics and "time_to_first_touch" not in metrics
    assert metrics["contact_reached_whole_trial"] == metrics["touch_reached_whole_trial"] == 1.0
    assert metrics["time_to_first_contact_whole_trial"] == pytest.approx(0.1)
    assert metrics["time_to_first_touch_whole_trial"] == pytest.approx(0.1)


def test_reach_feasibility_must_be_a_fraction():
    human_x = np.array([0.0, 0.1, 0.2, 0.3, 0.4, 0.4, 0.4, 0.4, 0.2, 0.0])
    trial = _fabricated_trial(np.zeros((10, 3)), human_x)
    with pytest.raises(ValueError, match="reach_feasibility"):
        trial_metrics(trial, reach_feasibility=1.5)
    hand_wave = trial_metrics(dataclasses.replace(trial, interaction="hand_wave"),
                              reach_feasibility=1.0)
    assert "reach_feasibility" not in hand_wave


def _min_jerk_speed(amplitude, duration, rate_hz):
    tau = np.arange(0.0, duration + 1e-9, 1.0 / rate_hz) / duration
    return amplitude / duration * MIN_JERK.deriv(1)(tau)


def test_sparc_of_a_minimum_jerk_profile_beats_the_same_with_an_oscillation():
    rate = 240.0
    smooth = _min_jerk_speed(0.3, 2.0, rate)
    t = np.arange(len(smooth)) / rate
    wobbly = smooth * (1.0 + 0.3 * np.sin(2 * np.pi * 3.0 * t))
    two_bumps = np.concatenate([smooth, smooth])  # a stop in the middle
    assert sparc(wobbly, rate) < sparc(smooth, rate) - 0.2
    assert sparc(two_bumps, rate) < sparc(smooth, rate) - 0.5
    assert -2.0 < sparc(smooth, rate) < -1.0  # a single smooth movement is close to -1.4


def test_sparc_is_independent_of_amplitude_duration_and_resting_ends():
    rate = 240.0
    base = sparc(_min_jerk_speed(0.3, 2.0, rate), rate)
    assert sparc(_min_jerk_speed(1.5, 2.0, rate), rate) == pytest.approx(base, abs=1e-12)
    for duration in (0.5, 1.0, 4.0):
        assert sparc(_min_jerk_speed(0.3, duration, rate), rate) == pytest.approx(base, abs=0.01)
    padded = np.concatenate([np.zeros(300), _min_jerk_speed(0.3, 2.0, rate), np.zeros(100)])
    assert sparc(padded, rate) == pytest.approx(base, abs=0.01)


def test_sparc_cut_off_ignores_fast_jitter_and_rejects_bad_input(caplog):
    rate = 240.0
    smooth = _min_jerk_speed(0.3, 2.0, rate)
    t = np.arange(len(smooth)) / rate
    jitter = smooth + 0.002 * np.sin(2 * np.pi * 40.0 * t)  # above the 10 Hz cut-off
    assert sparc(jitter, rate) == pytest.approx(sparc(smooth, rate), abs=0.01)
    assert np.isnan(sparc(np.zeros(50), rate)) and "zero" in caplog.text
    with pytest.raises(ValueError, match="speed"):
        sparc(np.ones((5, 2)), rate)
    with pytest.raises(ValueError, match="padding"):
        sparc(smooth, rate, padding=-1)


def test_the_hand_wave_has_no_contact_metrics():
    human_x = np.array([0.0, 0.1, 0.2, 0.3, 0.4, 0.4, 0.4, 0.4, 0.2, 0.0])
    robot_hand = np.zeros((10, 3))
    trial = _fabricated_trial(robot_hand, human_x, interaction="hand_wave")
    metrics = trial_metrics(trial, contact_distance=0.1)
    assert not set(metrics) & set(CONTACT_METRICS)
    assert set(metrics) == set(METRIC_NAMES) - set(CONTACT_METRICS)


def test_every_metric_is_documented_with_its_unit():
    text = (Path(__file__).resolve().parents[2] / "docs" / "simulation.md").read_text()
    rows = {
        line.split("|")[1].strip().strip("`"): [c.strip() for c in line.split("|")[1:-1]]
        for line in text.splitlines()
        if line.startswith("| `")
    }
    for name, unit in {**METRIC_UNITS, **PLACEMENT_METRIC_UNITS}.items():
        assert name in rows, f"{name} has no row in docs/simulation.md"
        assert rows[name][-1] == unit, (name, rows[name])
        assert rows[name][1], f"{name} has no formula in docs/simulation.md"


def test_ldlj_of_a_still_path_is_undefined(caplog):
    assert np.isnan(log_dimensionless_jerk(np.ones((20, 3)), 100.0))
    assert "never moves" in caplog.text
