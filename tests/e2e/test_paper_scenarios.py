"""Each paper scenario through the real processes (lockstep, max speed), judged by physics.

Criteria (r = 2 m, m = 4 kg, g = 9.81):
- paper-1 (on the 2 m tether, as the paper flew it): the vehicle circles at r*w = 1.57 m/s
  (within 5 %) at the path's altitude, attitude error settled below 0.01 rad; the tether holds
  the radius (within 1 cm of the path) and carries the centripetal force m (r w)^2 / l_t = 4.9 N
  (mean tension over the last 20 % within 15 % of it), and the lag behind x_d(t) stays bounded
  below the paper's 1 s (it is what the spin-up from rest lost, 1/k_v);
- paper-2a: 10.5 m/s (within 5 %); the tether, not the rotors, supplies the centripetal force
  m v^2 / r = 220 N (mean tension over the last 20 % within 15 % of it);
- paper-2b: drag of eq. (4) can only slow the vehicle: speed below 2a's, still a stable circle;
- paper-2c: after the mass change 4 -> 6 kg at 5 s the altitude error stays bounded (< 0.5 m,
  tether on; without integral action a standing error remains) and the true mass is 6 kg;
- paper-3: from ~178 deg the attitude recovers (error < 0.05 rad at the end, upright) and the
  vehicle comes back to the hold point (< 0.2 m).
"""

import numpy as np
import pytest

from gcs_tools.metrics import compute_metrics, final_mask
from simulator.scenario import load_scenario

pytestmark = pytest.mark.timeout(240)


def _metrics(flown, name, controller="paper"):
    log, paths = flown(name, controller)
    assert paths["tlog"].stat().st_size > 0 and (paths["metrics"]).is_file()
    assert log.metadata["source"] == "mavlink-processes"
    assert log.metadata["realtime_factor"] > 0
    return log, compute_metrics(log, load_scenario(name))


def test_paper_1_circles_at_r_omega_on_the_tether(flown):
    log, m = _metrics(flown, "paper-1")
    target, r, mass = 2.0 * np.pi / 4, 2.0, 4.0
    assert not m["diverged"]
    assert m["speed_final_mps"] == pytest.approx(target, rel=0.05)
    assert m["path_err_final_m"] < 0.01
    assert m["z_err_final_m"] < 0.05
    assert m["att_err_final_rad"] < 0.01
    tension = log.tether_tension_n[final_mask(log.t_s)]
    assert np.mean(tension) == pytest.approx(mass * target**2 / r, rel=0.15)
    assert 0.0 < m["lag_final_s"] < 1.0


def test_paper_2a_tether_carries_the_centripetal_force(flown):
    log, m = _metrics(flown, "paper-2a")
    v, r, mass = 10.5, 2.0, 4.0
    assert m["speed_final_mps"] == pytest.approx(v, rel=0.05)
    tension = log.tether_tension_n[final_mask(log.t_s)]
    assert np.mean(tension) == pytest.approx(mass * v**2 / r, rel=0.15)


def test_paper_2b_drag_slows_the_circle(flown):
    _, m2a = _metrics(flown, "paper-2a")
    _, m = _metrics(flown, "paper-2b")
    assert not m["diverged"]
    assert m["speed_final_mps"] < m2a["speed_final_mps"]
    assert m["speed_final_mps"] > 0.5 * 10.5
    assert m["path_err_final_m"] < 0.2 * 2.0


def test_paper_2c_altitude_bounded_after_mass_change(flown):
    log, m = _metrics(flown, "paper-2c")
    assert m["mass_before_event_kg"] == pytest.approx(4.0) and m["mass_after_event_kg"] == pytest.approx(6.0)
    assert m["z_err_after_event_peak_m"] < 0.5
    assert m["z_err_final_max_m"] < 0.5
    assert m["speed_after_event_mps"] == pytest.approx(10.5, rel=0.05)


def test_paper_3_recovers_attitude(flown):
    log, m = _metrics(flown, "paper-3")
    assert m["att_err_peak_rad"] > 2.5  # it really started upside down
    assert m["att_err_final_rad"] < 0.05
    q = log.q_wxyz[-1]
    upright_cos = 1.0 - 2.0 * (q[1] ** 2 + q[2] ** 2)  # R[2,2]: body z . NED down
    assert upright_cos > np.cos(np.radians(10))
    assert m["track_err_final_m"] < 0.2
