"""``sitl-autopilot``'s trust options as one real process: ``--gcs-host`` without
``--signing-key`` warns, ``--signing-key`` reports the key's fingerprint (or that the first
SETUP_SIGNING will set it), and a malformed key file is a clear error (exit 2, no traceback).
The HIL pair secret likewise: from ``--hil-key FILE`` or ``$SITL_HIL_KEY`` (its fingerprint
said), a warning without one, a clear error for a bad one."""

from __future__ import annotations

import os
import subprocess
import sys

from gcs_tools.processes import REPO_ROOT, free_udp_ports
from sitl_common import signing as sg


def _autopilot(*extra: str, hil_key: str | None = "") -> subprocess.CompletedProcess:
    """The autopilot for 0.3 s; ``hil_key``: $SITL_HIL_KEY (None: not set at all)."""
    env = {k: v for k, v in os.environ.items() if k != "SITL_HIL_KEY"}
    if hil_key is not None:
        env["SITL_HIL_KEY"] = hil_key
    sim, gcs, gcs_local, api, api_local = free_udp_ports(5)
    cmd = [
        sys.executable, "-m", "autopilot", "--no-log", "--duration", "0.3", "--sim-port", str(sim),
        "--gcs-port", str(gcs), "--gcs-local-port", str(gcs_local), "--api-port", str(api),
        "--api-local-port", str(api_local), *extra,
    ]  # fmt: skip
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=REPO_ROOT, env=env)


def test_gcs_host_without_a_key_warns_and_a_bad_key_file_is_a_clear_error(tmp_path):
    remote = ("--gcs-host", "192.0.2.1")  # TEST-NET-1: never reached
    run = _autopilot(*remote)
    assert run.returncode == 0, run.stderr
    assert "warning: --gcs-host 192.0.2.1 without --signing-key" in run.stderr
    sg.write_new_key(tmp_path / "k")
    run = _autopilot(*remote, "--signing-key", str(tmp_path / "k"), hil_key=sg.generate_key().hex())
    assert run.returncode == 0 and "warning" not in run.stderr, run.stderr
    assert f"signing key {sg.fingerprint(sg.load_key(tmp_path / 'k'))}" in run.stderr
    run = _autopilot("--signing-key", str(tmp_path / "missing"))
    assert run.returncode == 0 and "no key in" in run.stderr and "SETUP_SIGNING" in run.stderr
    (tmp_path / "bad").write_text("not a key\n")
    run = _autopilot("--signing-key", str(tmp_path / "bad"))
    assert run.returncode == 2 and "--signing-key" in run.stderr and "Traceback" not in run.stderr


def test_the_hil_key_from_a_file_or_the_environment_a_warning_without_and_an_error_when_bad(tmp_path):
    run = _autopilot(hil_key=None)
    assert run.returncode == 0 and "warning: no HIL key" in run.stderr, run.stderr
    key = sg.generate_key()
    run = _autopilot(hil_key=key.hex())
    assert run.returncode == 0 and "warning" not in run.stderr, run.stderr
    assert f"HIL key {sg.fingerprint(key)} from $SITL_HIL_KEY" in run.stderr
    other = sg.write_new_key(tmp_path / "hil.key")
    run = _autopilot("--hil-key", str(tmp_path / "hil.key"), hil_key=key.hex())  # the file wins
    assert run.returncode == 0 and f"HIL key {sg.fingerprint(other)} from {tmp_path / 'hil.key'}" in run.stderr
    for bad, why in ((("--hil-key", str(tmp_path / "missing")), "no HIL key in it"), ((), "hexadecimal")):
        run = _autopilot(*bad, hil_key="zz" * 32 if not bad else "")
        assert run.returncode == 2 and why in run.stderr and "Traceback" not in run.stderr, run.stderr
