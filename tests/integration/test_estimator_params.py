"""EST_TYPE over MAVLink on the real processes: with EST_TYPE 1 and a simulator that sends no
HIL_GPS (SIM_GPS_ENABLE 0) arming is denied with the estimator's reason and
ESTIMATOR_STATUS says it is aligned but has no position; back on the truth (EST_TYPE 0) it arms,
and EST_TYPE is then refused until disarmed."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink2

from .harness import AUTOPILOT_COMP, SIM_COMP, float_as_int32

INT32 = mavlink2.MAV_PARAM_TYPE_INT32


def test_est_type_gates_arming_and_is_refused_while_armed(rig):
    gcs = rig.gcs
    assert float_as_int32(gcs.set_param("SIM_GPS_ENABLE", 0, SIM_COMP, param_type=INT32).param_value) == 0
    assert float_as_int32(gcs.set_param("EST_TYPE", 1, param_type=INT32).param_value) == 1
    st = gcs.wait_for("ESTIMATOR_STATUS", None, 10.0, AUTOPILOT_COMP)
    assert st.flags & mavlink2.ESTIMATOR_ATTITUDE and not st.flags & mavlink2.ESTIMATOR_POS_HORIZ_ABS
    # the estimate is the state only from its alignment on: 50 good states (0.2 s simulated) end the
    # "state invalid" of the switch; three more 5 Hz reports are 0.6 s of simulated time later
    for _ in range(3):
        t_ms = st.time_usec // 1000
        st = gcs.wait_for("ESTIMATOR_STATUS", lambda m, t_ms=t_ms: m.time_usec // 1000 > t_ms, 10.0, AUTOPILOT_COMP)
    n = len(gcs.texts)
    ack = gcs.arm()
    assert ack.result == mavlink2.MAV_RESULT_TEMPORARILY_REJECTED
    gcs.drain(0.2)
    said = "".join(t for _, _, t in gcs.texts[n:])  # one text in chunks of 50 characters
    assert "arming denied: estimator not converged: no 3D GPS fix" in said, gcs.texts[n:]

    assert float_as_int32(gcs.set_param("EST_TYPE", 0, param_type=INT32).param_value) == 0
    assert gcs.arm().result == mavlink2.MAV_RESULT_ACCEPTED
    gcs.wait_armed(True)
    n = len(gcs.texts)
    assert float_as_int32(gcs.set_param("EST_TYPE", 1, param_type=INT32).param_value) == 0  # unchanged
    gcs.drain(0.2)
    assert "EST_TYPE changes only when disarmed" in "".join(t for _, _, t in gcs.texts[n:]), gcs.texts[n:]
    assert gcs.disarm().result == mavlink2.MAV_RESULT_ACCEPTED
