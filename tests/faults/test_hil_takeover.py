"""Issue 25 row 1: a stranger takes over the HIL peer role while the autopilot is silent.

The stranger heartbeats to the simulator's port as (1, 1) at 10 Hz and answers every HIL_SENSOR
it gets with zero rotor speeds, while the genuine autopilot is silent: SIGSTOPped for
:data:`SILENCE_S` (then SIGCONT), or SIGKILLed and restarted.

Before (the audit, main before issue 25): the stranger became the HIL peer (1,571 HIL_SENSOR),
drove the vehicle from 3 m into the ground, and the resumed or restarted autopilot stayed locked
out ("simulator link lost"); a signing key changed nothing.

What must hold now, the pair authenticated by its HIL secret (as gcs_tools.processes and the
harness start it): the stranger gets no HIL_SENSOR; after SIGCONT the vehicle still hovers
within 0.1 m in HOLD; after a restart lockstep resumes with the restarted autopilot within 30 s
and the peer switch is said on the ground link. Unauthenticated (no secret, full size only):
the stranger does take over during the silence (reported), but the resumed autopilot gets the
role back at its first heartbeat (not locked out).
"""

from __future__ import annotations

import signal
import time

import pytest
from integration.harness import HOLD_MODE
from pymavlink.dialects.v20 import common as mavlink2

from sitl_common.hil import FLAG_LOCKSTEP, FLAG_ROTOR_SPEEDS, MSGID_HIL_SENSOR, codecs

from .campaign import FULL, scaled

SILENCE_S = 2.0


class Usurper:
    """The stranger of row 1 (module docstring) on a :class:`faults.campaign.Stranger` socket."""

    def __init__(self, stranger, sim_port: int):
        self.s = stranger
        self.sim_port = sim_port
        mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
        self.hb = mav.heartbeat_encode(mavlink2.MAV_TYPE_QUADROTOR, mavlink2.MAV_AUTOPILOT_PX4, 0, 0, 4).pack(mav)
        self.act = codecs(1, 1)["HIL_ACTUATOR_CONTROLS"]
        self.hil_sensors = 0
        self._next_hb = 0.0

    def run(self, duration_s: float, tick) -> None:
        t_end = time.time() + duration_s
        while time.time() < t_end:
            if time.time() >= self._next_hb:
                self.s.send(self.hb, self.sim_port)
                self._next_hb = time.time() + 0.1
            try:
                data, _ = self.s.sock.recvfrom(65536)
            except (BlockingIOError, ConnectionRefusedError):
                tick()
                time.sleep(0.001)
                continue
            self.s.received += 1
            i = 0
            while i + 10 <= len(data) and data[i] == 0xFD:  # every frame, signed or not
                if (data[i + 7] | data[i + 8] << 8 | data[i + 9] << 16) == MSGID_HIL_SENSOR:
                    self.hil_sensors += 1
                    t_us = int.from_bytes(data[i + 10 : i + 18], "little")
                    reply = self.act.pack(0, t_us, FLAG_LOCKSTEP | FLAG_ROTOR_SPEEDS, *([0.0] * 16), 0)
                    self.s.send(reply, self.sim_port)
                i += 12 + data[i + 1] + (13 if data[i + 2] & 1 else 0)


def _peer_texts(h) -> list[str]:
    return [t for _c, _s, t in h.gcs.texts if "HIL peer now" in t]


def _silence(h, usurper: Usurper) -> None:
    ap = h.rig.autopilot
    ap.send_signal(signal.SIGSTOP)
    try:
        usurper.run(SILENCE_S, h.tick)
    finally:
        ap.send_signal(signal.SIGCONT)
    usurper.run(1.0, h.tick)  # the stranger goes on after the autopilot is back


def test_stranger_during_sigstop_of_the_autopilot(hover, figures):
    h = hover
    usurper = Usurper(h.stranger(), h.rig.ports.sim)
    t0 = time.time()
    _silence(h, usurper)
    fig = h.figures(t0, time.time(), after_s=1.5)
    figures.record(
        "HIL takeover while the autopilot is SIGSTOPped 2 s (authenticated pair; issue 25 row 1)",
        "no HIL_SENSOR to the stranger; hover within 0.1 m in HOLD after SIGCONT "
        "(before: 1,571 HIL_SENSOR to the stranger, vehicle into the ground, autopilot locked out)",
        hil_sensor_to_stranger=usurper.hil_sensors,
        peer_switch_texts=len(_peer_texts(h)),
        **fig,
    )
    assert usurper.hil_sensors == 0, fig
    h.rig.assert_alive()
    assert fig["hold_err_max_m"] < 0.1, fig
    hb = h.gcs.wait_heartbeat()
    assert hb.custom_mode == HOLD_MODE and hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED


def test_stranger_while_the_autopilot_is_killed_and_restarted(hover_factory, figures):
    if not FULL:
        pytest.skip("full size only (make faults): the SIGSTOP case covers the mechanism in make test")
    h = hover_factory()
    rig = h.rig
    usurper = Usurper(h.stranger(), rig.ports.sim)
    t0 = time.time()
    rig.autopilot.send_signal(signal.SIGKILL)
    rig.autopilot.wait(10.0)
    usurper.run(SILENCE_S, h.tick)
    rig.start_autopilot(name="autopilot-restart")
    t_restart = time.time()
    deadline = t_restart + 60.0
    while time.time() < deadline and not _peer_texts(h):  # the stranger keeps on while it starts
        usurper.run(0.2, h.tick)
        assert rig.sim.alive and rig.autopilot.alive, rig.tails()
    t_lockstep = rig.wait_lockstep(timeout=30.0)
    recovery_s = time.time() - t_restart
    usurper.run(1.0, h.tick)
    fig = h.figures(t0, time.time(), after_s=0.5)
    figures.record(
        "HIL takeover while the autopilot is SIGKILLed and restarted (authenticated pair; issue 25 row 1)",
        "no HIL_SENSOR to the stranger; the restarted autopilot is the peer (lockstep within 30 s), the "
        "switch said on the ground link (before: the restarted autopilot locked out)",
        hil_sensor_to_stranger=usurper.hil_sensors,
        recovery_s=recovery_s,
        sim_time_after_s=t_lockstep,
        peer_switch_texts=len(_peer_texts(h)),
        **{k: v for k, v in fig.items() if k in ("hb_gap_max_s", "to_stranger")},
    )
    assert usurper.hil_sensors == 0, fig
    assert recovery_s < 30.0
    assert _peer_texts(h), h.gcs.texts[-10:]
    assert rig.sim.alive and rig.autopilot.alive, rig.tails()


def test_unauthenticated_pair_the_resumed_autopilot_reclaims(hover_factory, figures):
    if not FULL:
        pytest.skip("full size only (make faults)")
    h = hover_factory(hil_key=False)
    usurper = Usurper(h.stranger(), h.rig.ports.sim)
    t0 = time.time()
    _silence(h, usurper)
    n_during = usurper.hil_sensors
    usurper.run(scaled(1, 2), h.tick)
    fig = h.figures(t0, time.time(), after_s=1.0)
    after = usurper.hil_sensors - n_during
    figures.record(
        "HIL takeover while the autopilot is SIGSTOPped 2 s (NO HIL secret: pinned by address only)",
        "the resumed autopilot gets the role back at its first heartbeat: no HIL_SENSOR to the stranger "
        "1 s after SIGCONT (during the silence the stranger IS the peer: an unauthenticated pair)",
        hil_sensor_to_stranger=n_during,
        hil_sensor_to_stranger_after_reclaim=after,
        peer_switch_texts=len(_peer_texts(h)),
        **fig,
    )
    h.rig.assert_alive()
    assert after == 0, fig
    assert len(_peer_texts(h)) >= 1, h.gcs.texts[-10:]
