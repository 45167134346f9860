"""FakeIiwaDriver over memq://: statuses every period, the arm following the commands with
its lag, every command recorded, bad commands counted, and the steady 200 Hz thread."""

import time

import numpy as np
import pytest
from drake import lcmt_iiwa_command, lcmt_iiwa_status
from pydrake.lcm import DrakeLcm

from pile_drake.hardware.fake_driver import FakeIiwaDriver

Q0 = np.array([0.1, 0.2, 0.3, -1.0, 0.0, 1.0, 0.0])


def command(q, utime=0):
    msg = lcmt_iiwa_command()
    msg.utime, msg.num_joints, msg.joint_position, msg.num_torques, msg.joint_torque = utime, len(q), list(q), 0, []
    return msg.encode()


def test_the_arm_follows_the_last_command_with_its_lag_and_every_command_is_recorded():
    lcm = DrakeLcm("memq://")
    driver = FakeIiwaDriver(lcm, Q0, lag=0.01, step_bound=np.full(7, 0.01))
    got = []
    lcm.Subscribe("IIWA_STATUS", lambda d: got.append(lcmt_iiwa_status.decode(d)))
    driver.step()
    lcm.HandleSubscriptions(0)
    np.testing.assert_allclose(got[-1].joint_position_measured, Q0)  # holds until commanded
    target = Q0 + 0.05
    lcm.Publish("IIWA_COMMAND", command(target, utime=got[-1].utime))
    lcm.Publish("IIWA_COMMAND", command([0.0] * 3))  # 3 joints: counted, not followed
    while lcm.HandleSubscriptions(0):
        pass
    for _ in range(200):  # 1 s: 100 lag constants
        driver.step()
    while lcm.HandleSubscriptions(0):
        pass
    assert got[-1].utime == 201 * 5000 and driver.published == 201
    np.testing.assert_allclose(got[-1].joint_position_measured, target, atol=1e-9)
    np.testing.assert_allclose(got[-1].joint_position_commanded, target)
    assert driver.bad_commands == 1 and driver.log.commands == 1 and driver.log.answered == 1
    # one period after the command the arm has moved 1 - exp(-0.5) of the way, not all of it
    np.testing.assert_allclose(got[1].joint_position_measured, Q0 + 0.05 * (1 - np.exp(-0.5)))


def test_paused_it_publishes_nothing_and_steady_it_publishes_at_200_hz():
    lcm = DrakeLcm("memq://")
    driver = FakeIiwaDriver(lcm, Q0)
    driver.paused.set()
    driver.step()
    assert driver.published == 0 and driver.t == 0.005  # its clock runs on
    driver.paused.clear()
    driver.start()
    time.sleep(0.5)
    driver.stop()
    assert 50 < driver.published < 150  # about 100 in 0.5 s; loose, the machine may be busy
    assert driver.t == pytest.approx(driver.published * 0.005 + 0.005)
