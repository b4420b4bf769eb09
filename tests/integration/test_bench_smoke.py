"""Smoke test of the benchmark suite: every section runs with very short durations and writes the
documented keys. No timing assertions: speed is measured by ``make bench`` only."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "bench"
sys.path.insert(0, str(BENCH))

import run_all  # noqa: E402
from lockstep import rtf_of_samples  # noqa: E402
from memory import growth_after_warmup  # noqa: E402
from realtime_jitter import jitter_of_arrivals  # noqa: E402
from sitl_procs import parse_summaries  # noqa: E402

KEYS = (
    "physics_step_us",
    "controller_update_us",
    "allocation_us",
    "inprocess_rtf",
    "rotorpy_rtf",
    "inprocess_vs_rotorpy",
    "udp_roundtrip_us",
    "mavlink_exchange_us",
    "lockstep_rtf_250hz",
    "lockstep_rtf_500hz",
    "lockstep_rtf_1000hz",
    "lockstep_cost_ratio_500hz",
    "lockstep_rtf_500hz_spread",
    "realtime_jitter_p99_ms",
    "realtime_jitter_max_ms",
    "realtime_overruns",
    "realtime_floor_python_p99_ms",
    "rss_growth_mb_sim",
    "rss_growth_mb_autopilot",
    "rss_growth_mb",
    "sweep_runs_per_s_1_worker",
    "sweep_runs_per_s_2_workers",
    "sweep_speedup_2_workers",
    "sweep_task_overhead",
    "sweep_processes_runs_per_s",
)


def test_rtf_of_samples_is_simulated_over_wall_time():
    # 2 simulated ms per wall ms for 3 s: factor 2 overall and in every 1 s bin
    samples = [(k * 0.01, 20 * k) for k in range(301)]
    r = rtf_of_samples(samples)
    assert r["rtf_overall"] == pytest.approx(2.0)
    assert r["rtf"] == pytest.approx(2.0)
    assert len(r["rtf_bins"]) == 3
    assert math.isnan(rtf_of_samples([(0.0, 0)])["rtf"])


def test_jitter_of_arrivals_finds_late_steps():
    period = 0.002
    arrivals = [k * period for k in range(1000)]
    arrivals[500] += 0.0015  # one step 1.5 ms late: two intervals off by 1.5 ms
    del arrivals[700]  # one step missing: a 2-period interval
    s = jitter_of_arrivals(arrivals, period)
    assert s["max_ms"] == pytest.approx(2.0)
    assert s["p50_ms"] == pytest.approx(0.0, abs=1e-9)
    assert s["gt_1_5_periods"] == 2  # the late step's long interval and the missing step's
    assert s["gt_2_periods"] == 0  # exactly 2 periods is not more than 2


def test_python_timer_probe_wakes_on_the_period_grid():
    from timer_floor import python_probe

    wakes = python_probe(500.0, 0.3)
    assert all(b > a for a, b in zip(wakes, wakes[1:]))
    assert 0.25 <= wakes[-1] - wakes[0] <= 0.45
    # a wake-up per period unless the machine stalled: most of the 150 deadlines are seen
    assert 100 <= len(wakes) <= 152


def test_growth_after_warmup_ignores_the_warmup():
    samples = [(float(t), 100.0 + (50.0 if t < 10 else 0.0) + 0.01 * t) for t in range(0, 100)]
    base, end, growth = growth_after_warmup(samples, warmup_sim_s=10.0)
    assert base == pytest.approx(100.1) and end == pytest.approx(100.99)
    assert growth == pytest.approx(0.89)


def test_parse_summaries_reads_both_exit_lines():
    sim = (
        "sitl-sim: stopped at t = 34.138 s: 17069 exchanges, real-time factor 5.19, 122 re-sends, "
        "0 stale replies, 0 dropped datagrams/frames"
    )
    ap = "sitl-autopilot: 17069 control steps, 3 overruns, 0 control errors, 0 malformed datagrams dropped"
    s = parse_summaries(sim, ap)
    assert s["sim_exchanges"] == 17069 and s["sim_resends"] == 122 and s["ap_overruns"] == 3
    assert parse_summaries("", "") == {}


def test_check_targets_flags_misses():
    t = run_all.check_targets({"lockstep_rtf_500hz": 5.0, "rss_growth_mb": 0.1})
    assert t["lockstep_rtf_500hz"]["met"] is False
    assert t["rss_growth_mb"]["met"] is True
    assert t["realtime_jitter_p99_ms"]["met"] is None  # not measured


@pytest.mark.timeout(240)
def test_quick_suite_runs_every_section_and_writes_the_keys(tmp_path):
    out = tmp_path / "results.json"
    res = run_all.run_suite(quick=True, out=out)
    assert res["errors"] == {}, res["errors"]
    on_disk = json.loads(out.read_text())
    for key in KEYS:
        assert key in on_disk, key
    for key in (
        "physics_step_us",
        "controller_update_us",
        "inprocess_rtf",
        "udp_roundtrip_us",
        "mavlink_exchange_us",
        "lockstep_rtf_250hz",
        "lockstep_rtf_500hz",
        "lockstep_rtf_1000hz",
        "sweep_runs_per_s_2_workers",
        "gym_steps_per_s",
        "gym_reset_ms",
    ):
        assert on_disk[key] > 0, key  # a measured quantity, not a placeholder
    assert on_disk["lockstep_details"]["500hz_window1"]["armed_at_end"] is True  # the controller was flying
    m = on_disk["machine"]
    assert m["cpu_count"] >= 1 and m["versions"]["python"] and m["date"]
    assert set(on_disk["targets"]) == set(run_all.TARGETS)


def test_fastframe_is_wire_compatible_with_pymavlink():
    from pymavlink.dialects.v20 import common as mavlink2
    from udp_floor import FastFrame

    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=25)
    mav.robust_parsing = True
    ours = FastFrame(mavlink2.MAVLink_hil_sensor_message, 1, 25)
    frame = ours.pack(123456, 0.5, -0.25, -9.81, 0.01, 0.02, 0.03, 0.21, 0.0, 0.42, 955.0, 0.0, 2.5, 15.0, 0x1FFF, 0)
    (msg,) = mav.parse_buffer(frame)
    assert msg.get_msgId() == mavlink2.MAVLINK_MSG_ID_HIL_SENSOR  # CRC and framing accepted
    assert msg.time_usec == 123456 and msg.zacc == pytest.approx(-9.81) and msg.fields_updated == 0x1FFF
    # the other way: pymavlink's zero-trimmed frame decoded by FastFrame
    act = FastFrame(mavlink2.MAVLink_hil_actuator_controls_message, 1, 1)
    buf = mav.hil_actuator_controls_encode(777, [0.25, 0.5] + [0.0] * 14, 128, 1).pack(mav)
    v = act.unpack(buf)
    assert v[0] == 777 and v[1] == 1 and v[2:4] == (0.25, 0.5) and v[-1] == 128
    corrupt = bytearray(buf)
    corrupt[12] ^= 0xFF
    assert act.unpack(bytes(corrupt)) is None  # bad CRC rejected
    assert act.unpack(frame) is None  # another message type
