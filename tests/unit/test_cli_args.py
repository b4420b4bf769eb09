"""Command-line pieces shared by sitl-sim, sitl-autopilot and sitl-gcs (sitl_common.cli_args)."""

from __future__ import annotations

import argparse
import io

import pytest

from sitl_common import signing as sg
from sitl_common.cli_args import add_process_tuning, hil_auth_from_args, positive_float
from sitl_common.hil_auth import ENV_VAR

KEY = bytes(range(32))


def test_positive_float_takes_finite_positive_numbers_only():
    assert positive_float("2.5") == 2.5
    for bad, why in (("abc", "is not a number"), ("0", "positive"), ("-1", "positive"), ("inf", "positive")):
        with pytest.raises(argparse.ArgumentTypeError, match=why):
            positive_float(bad)


def test_process_tuning_options():
    p = argparse.ArgumentParser()
    add_process_tuning(p, "the UDP port", "sitl-autopilot")
    args = p.parse_args(["--cpu", "auto", "--rt-priority", "5"])
    assert (args.cpu, args.rt_priority) == ("auto", 5)
    assert (p.parse_args([]).cpu, p.parse_args([]).rt_priority) == (None, None)


def test_hil_key_from_a_file_the_environment_or_a_warning(tmp_path, monkeypatch):
    monkeypatch.delenv(ENV_VAR, raising=False)
    err = io.StringIO()
    assert hil_auth_from_args("sitl-x", None, lambda: 0, "anyone may answer", err) == (None, "none")
    assert "sitl-x: warning: no HIL key" in err.getvalue() and "anyone may answer" in err.getvalue()
    sg.save_key(tmp_path / "k", KEY)
    err = io.StringIO()
    auth, source = hil_auth_from_args("sitl-x", str(tmp_path / "k"), lambda: 0, "", err)
    assert auth is not None and auth.key == KEY and source == str(tmp_path / "k") and err.getvalue() == ""
    monkeypatch.setenv(ENV_VAR, KEY.hex())
    auth, source = hil_auth_from_args("sitl-x", None, lambda: 0, "", err)
    assert auth is not None and source == f"${ENV_VAR}"
    err = io.StringIO()
    assert hil_auth_from_args("sitl-x", str(tmp_path / "missing"), lambda: 0, "", err) is None
    assert err.getvalue().startswith("sitl-x: error: --hil-key: ") and "no HIL key in it" in err.getvalue()
