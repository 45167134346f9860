"""CommandLog: the figures of a command stream as the arm sees it."""

import threading

import numpy as np
import pytest

from pile_drake.hardware.command_log import CommandLog


def test_steps_gaps_and_accelerations_are_measured_against_the_bound():
    log = CommandLog(step_bound=[0.01, 0.02])
    q = np.zeros(2)
    for k, (wall, dq) in enumerate([(0.0, [0, 0]), (0.005, [0.005, 0]), (0.010, [0.005, 0.01]), (0.030, [0, 0])]):
        log.status(wall, 5000 * k)
        q = q + np.asarray(dq)
        log.command(wall + 0.001, 5000 * k, q)
    s = log.summary(period=0.005)
    assert s["commands"] == s["statuses"] == 4 and s["fraction_answered"] == 1.0
    assert s["largest_step_rad"] == pytest.approx(0.01)
    assert s["largest_step_fraction_of_bound"] == pytest.approx(0.5)  # 0.005 of 0.01, 0.01 of 0.02
    assert s["longest_command_gap_s"] == pytest.approx(0.020)
    assert s["longest_status_gap_s"] == pytest.approx(0.020)
    # the step changes by at most 0.01 rad (joint 2: 0.01 then 0): 0.01 / 0.005² = 400 rad/s²
    assert s["largest_acceleration_rad_s2"] == pytest.approx(400.0)
    np.testing.assert_allclose(log.positions()[-1], [0.01, 0.01])


def test_a_status_sent_again_counts_once_and_an_unanswered_one_counts_against_the_fraction():
    log = CommandLog()
    log.status(0.0, 5000)
    log.status(0.001, 5000)  # the same status again (a lock-step robot's resend)
    log.command(0.002, 5000, [0.0])
    log.command(0.003, 5000, [0.0])  # its second answer is not a second status answered
    log.status(0.005, 10000)
    log.status(0.010, 15000)
    log.command(0.011, 15000, [0.0])  # the newest answered, 10000 never
    s = log.summary()
    assert (s["statuses"], s["commands"], s["fraction_answered"]) == (3, 3, pytest.approx(2 / 3))
    assert s["largest_step_fraction_of_bound"] is None  # no bound given


def test_two_threads_may_record_at_once():
    log = CommandLog(keep=10)
    threads = [threading.Thread(target=lambda: [log.status(0.0, k) for k in range(5000)]) for _ in range(2)]
    threads += [threading.Thread(target=lambda: [log.command(0.0, k, [0.0]) for k in range(5000)])]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert log.commands == 5000 and len(log.recent) == 10


def test_a_listener_that_missed_a_message_measures_only_across_consecutive_answers():
    log = CommandLog(step_bound=[0.01], period_us=5000)
    for utime, q in [(5000, 0.0), (10000, 0.005), (20000, 0.015), (25000, 0.02)]:  # the one of 15000 was missed
        log.command(utime / 1e6, utime, [q])
    s = log.summary()
    assert s["unpaired_commands"] == 1
    assert s["largest_step_rad"] == pytest.approx(0.005)  # not the 0.01 across the gap
    assert s["longest_command_gap_s"] == pytest.approx(0.005)
