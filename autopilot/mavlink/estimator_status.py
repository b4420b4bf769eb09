"""ESTIMATOR_STATUS (230) of the autopilot's estimator (EST_TYPE 1; nothing with EST_TYPE 0):
flags (ESTIMATOR_STATUS_FLAGS) and test ratios (:meth:`autopilot.estimation.estimator.Estimator.status`),
``time_usec`` the autopilot time [us]. A telemetry builder (``telemetry.BUILDERS``)."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink2

MSGID_ESTIMATOR_STATUS = mavlink2.MAVLINK_MSG_ID_ESTIMATOR_STATUS
RATE_HZ = 5.0


def estimator_status(e, s) -> tuple:
    """The frames of ESTIMATOR_STATUS for snapshot ``s`` (empty when no estimator runs)."""
    st = s.estimator
    if st is None:
        return ()
    flags, vel, pos_h, pos_v, mag, acc_h, acc_v = st
    t_us = int(round(s.now_s * 1e6))
    return (
        e.message(
            mavlink2.MAVLink_estimator_status_message(t_us, flags, vel, pos_h, pos_v, mag, 0.0, 0.0, acc_h, acc_v)
        ),
    )
