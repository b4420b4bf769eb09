"""Parameters over MAVLink: the autopilot's own (component 1) and the simulator's SIM_* (component
25) reached through the autopilot's routing.

Criteria: PARAM_REQUEST_LIST gives param_count PARAM_VALUEs with every index 0..count-1 exactly
once and the declared schema's names; a PARAM_SET is echoed with the value now in force; NaN and
out-of-range values are rejected with a STATUSTEXT and the value stays unchanged; integer
parameters travel PX4 style (the int32's bytes in the float).

Physics of SIM_MASS (the plain 'paper' law, HOLD at 2 m): the law has no integral action, so at
hover a true mass m above the controller's mass m_c (CTRL_MASS) leaves a steady altitude error
e with m_c (g + k_v k_p e) = m g (eq. 9 and 19-20 with v = 0), i.e. the vehicle sags by
e = (m / m_c - 1) g / (k_v k_p).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.param_table import all_param_specs
from simulator.sim_params import SIM_PARAM_NAMES

from .harness import AUTOPILOT_COMP, SIM_COMP, float_as_int32
from .test_flight import take_off

REAL32 = mavlink2.MAV_PARAM_TYPE_REAL32
INT32 = mavlink2.MAV_PARAM_TYPE_INT32


def param_list(gcs, component: int, timeout: float = 20.0) -> dict:
    """PARAM_REQUEST_LIST to (1, component); PARAM_REQUEST_READ by index for any missing (as QGC)."""
    got: dict[int, object] = {}
    gcs.mav.param_request_list_send(1, component)
    first = gcs.wait_for("PARAM_VALUE", None, 5.0, component)
    count = first.param_count
    got[first.param_index] = first
    for attempt in range(3):
        try:
            while len(got) < count:
                m = gcs.wait_for("PARAM_VALUE", None, 2.0 if attempt else timeout / 2, component)
                assert m.param_count == count, (m, count)
                got.setdefault(m.param_index, m)
        except AssertionError:
            for i in set(range(count)) - set(got):
                gcs.mav.param_request_read_send(1, component, b"", i)
    return {"count": count, "by_index": got}


@pytest.mark.parametrize(
    "component, names",
    [
        (AUTOPILOT_COMP, [s.name for s in all_param_specs()]),
        (SIM_COMP, list(SIM_PARAM_NAMES)),
    ],
)
def test_param_list_is_complete_and_consistent(rig, component, names):
    listing = param_list(rig.gcs, component)
    count, by_index = listing["count"], listing["by_index"]
    assert count == len(names)
    assert sorted(by_index) == list(range(count))
    assert sorted(m.param_id for m in by_index.values()) == sorted(names)
    for m in by_index.values():
        assert math.isfinite(m.param_value) and m.param_type in (REAL32, INT32)


def test_autopilot_param_set_echo_and_rejections(rig):
    gcs = rig.gcs
    before = gcs.get_param("PAP_KV")
    assert before.param_index >= 0
    echo = gcs.set_param("PAP_KV", 1.75)
    assert echo.param_value == pytest.approx(1.75, abs=1e-6)
    assert gcs.get_param("PAP_KV").param_value == pytest.approx(1.75, abs=1e-6)

    for bad in (math.nan, math.inf, 1000.0, -1.0):  # PAP_KV range [0, 100]
        n_texts = len(gcs.texts)
        echo = gcs.set_param("PAP_KV", bad)
        assert echo.param_value == pytest.approx(1.75, abs=1e-6), bad
        gcs.drain(0.1)
        assert any("PAP_KV" in t for _, _, t in gcs.texts[n_texts:]), (bad, gcs.texts[n_texts:])
    assert gcs.get_param("PAP_KV").param_value == pytest.approx(1.75, abs=1e-6)

    # Integer parameter, PX4 bytewise encoding both ways.
    echo = gcs.set_param("COM_OBL_ACT", 2, param_type=INT32)
    assert echo.param_type == INT32 and float_as_int32(echo.param_value) == 2
    echo = gcs.set_param("COM_OBL_ACT", 7, param_type=INT32)  # not one of 1 = hold, 2 = land
    assert float_as_int32(echo.param_value) == 2

    # Unknown name: no PARAM_VALUE, a STATUSTEXT naming it.
    gcs.mav.param_set_send(1, AUTOPILOT_COMP, b"NO_SUCH_PARAM", 1.0, REAL32)
    gcs.wait_for("STATUSTEXT", lambda m: "NO_SUCH_PARAM" in m.text, 5.0, AUTOPILOT_COMP)


def test_sim_param_set_through_the_autopilot_changes_truth(rig):
    gcs = rig.gcs
    mass = gcs.get_param("SIM_MASS", SIM_COMP)
    assert mass.param_value == pytest.approx(4.0)  # config/vehicles/paper_quad.yaml
    echo = gcs.set_param("SIM_MASS", 4.4, SIM_COMP)
    assert echo.param_value == pytest.approx(4.4, abs=1e-6)
    gcs.wait_for("NAMED_VALUE_FLOAT", lambda m: m.name == "TRUE_MASS" and abs(m.value - 4.4) < 1e-5, 10.0, SIM_COMP)
    for bad in (0.0, math.nan, 5000.0):
        n_texts = len(gcs.texts)
        echo = gcs.set_param("SIM_MASS", bad, SIM_COMP)
        assert echo.param_value == pytest.approx(4.4, abs=1e-6), bad
        gcs.drain(0.1)
        assert any(c == SIM_COMP and "SIM_MASS" in t for c, _, t in gcs.texts[n_texts:]), gcs.texts[n_texts:]
    truth = gcs.wait_for("NAMED_VALUE_FLOAT", lambda m: m.name == "TRUE_MASS", 10.0, SIM_COMP)
    assert truth.value == pytest.approx(4.4, abs=1e-5)


def mean_z(gcs, sim_s: float) -> float:
    return float(np.mean([m.z for m in gcs.collect_positions(sim_s)]))


def test_heavier_sim_mass_makes_the_paper_law_sag_by_its_steady_state_error(rig):
    gcs = rig.gcs
    m_c = gcs.get_param("CTRL_MASS").param_value
    k_v = gcs.get_param("PAP_KV").param_value
    k_p = gcs.get_param("PAP_KP").param_value
    assert gcs.get_param("CTRL_TYPE").param_value == 0.0  # 'paper' (int32 0 has all-zero bytes)
    take_off(gcs, 2.0, settle_s=8.0)
    z_nominal = mean_z(gcs, 2.0)
    assert abs(z_nominal + 2.0) < 0.05  # true mass = controller mass: no steady error

    m_true = 1.1 * m_c
    assert gcs.set_param("SIM_MASS", m_true, SIM_COMP).param_value == pytest.approx(m_true, rel=1e-6)
    gcs.wait_sim_time(gcs.sim_time_s() + 10.0)  # position loop: zeta 0.43, wn 1.7 rad/s -> ~6 s
    z_heavy = mean_z(gcs, 2.0)
    g = 9.80665
    expected = (m_true / m_c - 1.0) * g / (k_v * k_p)  # 0.33 m with the defaults
    sag = z_heavy - z_nominal  # NED: down is positive
    assert sag == pytest.approx(expected, rel=0.2), (sag, expected)

    # And back: the same mass as the controller's, no sag.
    gcs.set_param("SIM_MASS", m_c, SIM_COMP)
    gcs.wait_sim_time(gcs.sim_time_s() + 10.0)
    assert mean_z(gcs, 2.0) == pytest.approx(z_nominal, abs=0.05)
