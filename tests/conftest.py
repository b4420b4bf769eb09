"""Test levels, one folder each, each a pytest marker given by its folder:

- ``unit``: pure code, in this process, no sockets (``make test-fast``);
- ``process``: one real component over loopback UDP (an in-process node, or one child process);
- ``integration``: sitl-sim and sitl-autopilot as real processes;
- ``e2e``: the paper's scenarios and the sitl-gcs command line end to end;
- ``clients``: MAVSDK and MAVProxy against the real processes;
- ``faults``: the fault campaign against the real processes (reduced here, whole in ``make faults``).

Network tests send only to 127.0.0.1, on ports the kernel picks.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

LEVELS = ("unit", "process", "integration", "e2e", "clients", "faults")
_HERE = Path(__file__).resolve().parent


def _own_port_range() -> str:
    """Ports picked for children (``free_udp_ports``) come from a range of this worker's own,
    below the kernel's ephemeral range: two xdist workers, or a client's port-0 socket, never
    take a port another test picked and has not bound yet. Children inherit it."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    k = int(worker[2:]) if worker.startswith("gw") and worker[2:].isdigit() else 6
    lo = 20000 + 1500 * (k % 7)  # 20000-30499: seven ranges, clear of 18570+N and of 32768 up
    return f"{lo}-{lo + 1499}"


os.environ["SITL_FREE_PORTS"] = _own_port_range()


def _default_stop_signals() -> None:
    """The children start with SIGINT and SIGHUP at their defaults, however this run was started:
    an ignored signal is inherited across exec, so under ``nohup`` (SIGHUP ignored) or as a
    shell's background job without job control (SIGINT ignored) the processes would rightly
    ignore them (sitl-autopilot keeps an inherited SIG_IGN for SIGHUP, as nohup intends; Python
    installs no KeyboardInterrupt handler for an ignored SIGINT) and the tests that send them
    would wait for exits that never come."""
    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if signal.getsignal(signal.SIGHUP) == signal.SIG_IGN:
        signal.signal(signal.SIGHUP, signal.SIG_DFL)


_default_stop_signals()


def pytest_collection_modifyitems(config, items):
    for item in items:
        rel = Path(str(item.fspath)).resolve().relative_to(_HERE)
        level = rel.parts[0] if len(rel.parts) > 1 else None
        if level not in LEVELS:
            raise pytest.UsageError(f"{rel}: every test lives in one of tests/{{{','.join(LEVELS)}}}/")
        item.add_marker(getattr(pytest.mark, level))


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """``item.rep_call``: the test's own report, so that fixtures can print the processes'
    output after a failure."""
    rep = (yield).get_result()
    if rep.when == "call":
        item.rep_call = rep
