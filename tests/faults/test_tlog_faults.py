"""The autopilot's .tlog hits a file-size limit (EFBIG: ``prlimit --fsize``) or a full disk
(ENOSPC: a 256 KB tmpfs as its log directory, in a mount namespace of its own) mid-flight.

What must hold: the vehicle keeps hovering (within 0.1 m for 3 s of simulated time after the
failure, armed, in HOLD); the failure is announced by exactly one STATUSTEXT; the heartbeat
keeps coming; what was written before the failure is readable by pymavlink but at most the last
record (a write cut by the limit).
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import pytest
from integration.harness import HOLD_MODE
from pymavlink.dialects.v20 import common as mavlink2

from .campaign import tlog_check

LIMIT_BYTES = 1 << 20


def _fsize_wrapper(_log_dir: Path) -> tuple:
    return ("prlimit", f"--fsize={LIMIT_BYTES}")


def _tmpfs_wrapper(log_dir: Path) -> tuple:
    script = 'mkdir -p "$0" && mount -t tmpfs -o size=256k tmpfs "$0" && exec "$@"'
    return ("unshare", "-m", "sh", "-c", script, str(log_dir))


def _tmpfs_works() -> bool:
    import subprocess

    if shutil.which("unshare") is None:
        return False
    probe = subprocess.run(["unshare", "-m", "sh", "-c", "mount -t tmpfs tmpfs /mnt"], capture_output=True)
    return probe.returncode == 0


CASES = {"EFBIG (file size limit)": _fsize_wrapper, "ENOSPC (disk full)": _tmpfs_wrapper}


@pytest.mark.parametrize("case", sorted(CASES))
def test_tlog_write_failure_keeps_the_vehicle_flying(case, hover_factory, tmp_path, figures):
    if CASES[case] is _tmpfs_wrapper and not _tmpfs_works():
        pytest.skip("this machine cannot mount a tmpfs in a mount namespace (unshare -m)")
    name = "rig-" + case.split()[0].lower()
    log_dir = tmp_path / name / "tlogs"
    h = hover_factory(name=name, autopilot_wrapper=CASES[case](log_dir))
    gcs = h.gcs
    texts0 = len(gcs.texts)
    t0 = time.time()
    gcs.wait_for("STATUSTEXT", lambda m: "log" in m.text.lower(), 60.0, 1)
    t_fail = time.time()
    sim_fail = gcs.sim_time_s()
    gcs.wait_sim_time(sim_fail + 3.0, timeout=60.0)
    gcs.drain(1.0)
    texts = [t for _c, _s, t in gcs.texts[texts0:] if "log" in t.lower()]
    fig = h.figures(t_fail, time.time(), after_s=0.0)  # before the slow log check, while reading
    # the log as the autopilot sees it (its own mount namespace for the tmpfs case)
    root = Path(f"/proc/{h.rig.autopilot.pid}/root")
    logs = sorted((root / log_dir.relative_to("/")).glob("*.tlog"))
    framed, parsed = tlog_check(logs[0]) if logs else (0, 0)
    figures.record(
        f"tlog write failure: {case}",
        "hover within 0.1 m in HOLD after the failure, one STATUSTEXT, heartbeat, the log readable",
        failed_after_s=t_fail - t0,
        texts=len(texts),
        tlog_records=framed,
        tlog_records_lost=framed - parsed,
        **{k: v for k, v in fig.items() if k in ("hb_gap_max_s", "hold_err_max_m")},
    )
    h.rig.assert_alive()
    assert len(texts) == 1, texts
    assert fig["hold_err_max_m"] < 0.1, fig
    assert fig["hb_gap_max_s"] < 2.0, fig
    hb = gcs.wait_heartbeat()
    assert hb.custom_mode == HOLD_MODE and hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
    assert framed > 0 and framed - parsed <= 1, (framed, parsed)
