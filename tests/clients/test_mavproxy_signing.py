"""MAVProxy's signing commands against ``sitl-autopilot --signing-key FILE`` (FILE missing):
``signing setup PASSPHRASE`` sets the key by SETUP_SIGNING (trust on first use; the autopilot
saves sha256(PASSPHRASE) in FILE, mode 0600), then MAVProxy's signed commands work,
``signing disable`` (local: unsigned again) makes them change nothing, and ``signing key
PASSPHRASE`` brings them back. Effects are checked from our own pymavlink ground station on the
API link (signed with the same key once it is set)."""

from __future__ import annotations

import os
import stat
import time

import pytest

from sitl_common import signing as sg

from .test_mavproxy import MavProxy

pytest.importorskip("MAVProxy", reason="MAVProxy is not installed (test extra: pip install MAVProxy)")

PASSPHRASE = "difftraj-test-passphrase"


def test_mavproxy_signing_setup_key_and_disable(rig_factory, tmp_path):
    key_file = tmp_path / "vehicle.key"
    rig = rig_factory(gcs_on="api", autopilot_args=("--signing-key", str(key_file)))
    gcs = rig.gcs
    mp = MavProxy(rig, tmp_path / "mavproxy")
    mp.wait_output("Detected vehicle 1:1", 30.0)
    mp.wait_output("Received", 30.0)  # its parameter list (it sets only parameters it knows)
    assert not key_file.exists()

    mp.command("signing setup " + PASSPHRASE, "Setup signing key")
    deadline = time.monotonic() + 10.0
    while not any("trust on first use" in t for _, _, t in gcs.texts):
        assert time.monotonic() < deadline, gcs.texts
        gcs.drain(0.1)
    key = sg.passphrase_key(PASSPHRASE)
    assert sg.load_key(key_file) == key and stat.S_IMODE(os.stat(key_file).st_mode) == 0o600
    gcs.link.enable_signing(key)

    mp.send("param set PAP_KV 1.6")  # signed by MAVProxy now
    gcs.wait_for("PARAM_VALUE", lambda m: m.param_id == "PAP_KV" and abs(m.param_value - 1.6) < 1e-6, 10.0)
    mp.command("arm throttle", "COMPONENT_ARM_DISARM: ACCEPTED")
    gcs.wait_armed(True)
    mp.command("disarm", "COMPONENT_ARM_DISARM: ACCEPTED")
    gcs.wait_armed(False)

    mp.command("signing disable", "Disabled signing")  # unsigned again: nothing it sends counts
    mark = len(mp.proc.stdout_text())
    mp.send("param set PAP_KV 1.7")
    mp.send("arm throttle")
    gcs.drain(3.0)
    assert "ACCEPTED" not in mp.proc.stdout_text()[mark:]
    assert gcs.get_param("PAP_KV").param_value == pytest.approx(1.6)
    assert not gcs.heartbeat().base_mode & 128
    assert any(t.startswith("signing: rejected") for _, _, t in gcs.texts), gcs.texts[-8:]

    mp.command("signing key " + PASSPHRASE, "Setup signing key")
    mp.send("param set PAP_KV 1.8")
    gcs.wait_for("PARAM_VALUE", lambda m: m.param_id == "PAP_KV" and abs(m.param_value - 1.8) < 1e-6, 10.0)
    assert mp.proc.alive
