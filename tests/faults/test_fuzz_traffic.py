"""Mutation fuzzing of recorded real traffic, every port, from a fixed seed (:mod:`faults.mutate`).

10^5 datagrams per port under ``make faults``, 5 * 10^3 in ``make test``, from a stranger's
socket while the vehicle hovers at 3 m in HOLD.

What must hold, every port: both processes keep running with no traceback; the heartbeat keeps
coming (gap < 2 s of wall time); the autopilot answers afterwards.
Where nothing the stranger sends may be obeyed — the simulator port (only the pinned autopilot
drives the physics), the autopilot's simulator-side socket (only the pinned simulator feeds it),
and the ground links when a signing key is set — in addition: simulated time keeps advancing
during the attack (>= 5 % of its rate before), the vehicle stays within 0.1 m of its hover point, armed, in HOLD, its
parameters unchanged, and (simulator-side socket, signed ground links) the stranger gets
nothing back.
Without a key the ground links must obey valid commands from anyone (MAVLink has no other
authentication), so there only survival is required.
"""

from __future__ import annotations

import itertools
import time

import pytest
from integration.harness import HOLD_MODE, SIM_COMP
from pymavlink.dialects.v20 import common as mavlink2

from .campaign import MIN_RATE_SHARE, scaled
from .mutate import Mutator, frames

N = scaled(5_000, 100_000)
HB_GAP_MAX_S = 2.0
HOLD_M = 0.1

# port under attack -> (corpus parts to mutate, signed ground links, strict: nothing may change)
CASES = {
    "sim": (("actuators", "sim"), False, True),
    "autopilot_hil": (("sim", "actuators"), False, True),
    "gcs-signed": (("gcs", "autopilot"), True, True),
    "api-signed": (("gcs", "autopilot"), True, True),
    "gcs-open": (("gcs", "autopilot"), False, False),
}


def fuzz(h, port: int, mutator, n: int) -> None:
    """Paced (~10^4 datagrams per wall second) so that the kernel's receive buffer does not drop
    most of them before the process sees them."""
    stranger = h.stranger()
    for i, data in enumerate(itertools.islice(mutator, n)):
        stranger.send(data, port)
        if i % 50 == 49:
            h.tick()
            stranger.drain()
            time.sleep(0.003)


@pytest.mark.parametrize("case", sorted(CASES))
def test_mutated_traffic(case, hover_factory, corpus, figures):
    parts, signed, strict = CASES[case]
    h = hover_factory(signed=signed)
    gcs = h.gcs
    kv = gcs.get_param("PAP_KV").param_value
    mass = gcs.get_param("SIM_MASS", SIM_COMP).param_value
    rate0 = h.baseline_rate()
    port = h.port(case.split("-")[0])
    mutator = Mutator(frames(sum((corpus[p] for p in parts), [])), seed=2026)
    t0 = time.time()
    fuzz(h, port, mutator, N)
    t1 = time.time()
    fig = h.figures(t0, t1, after_s=1.5, sim_rate_before=rate0)
    figures.record(
        f"fuzz {case}",
        "alive, heartbeat gap < 2 s, answering"
        + ("; simulated time advancing, hover within 0.1 m, HOLD, parameters unchanged" if strict else ""),
        datagrams=N,
        **fig,
    )
    h.rig.assert_alive()
    assert fig["hb_gap_max_s"] < HB_GAP_MAX_S, fig
    assert gcs.get_param("PAP_KV").param_id == "PAP_KV"
    if strict:
        assert fig["sim_rate"] >= MIN_RATE_SHARE * rate0, fig
        assert gcs.wait_sim_time(gcs.sim_time_s() + 1.0, timeout=30.0)
        assert fig["hold_err_max_m"] < HOLD_M, fig
        hb = gcs.wait_heartbeat()
        assert hb.custom_mode == HOLD_MODE and hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
        assert gcs.get_param("PAP_KV").param_value == kv
        assert gcs.get_param("SIM_MASS", SIM_COMP).param_value == mass
        if case != "sim":  # the simulator answers its clients (tools) by design
            assert fig["to_stranger"] == 0, fig
    for proc in h.rig.procs:
        assert "Traceback" not in proc.stderr_text(), proc.tail()
