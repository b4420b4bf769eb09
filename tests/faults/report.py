"""docs/reliability.md from the fault campaign's figures (``make faults``).

Usage: ``python tests/faults/report.py FIGURES.json OUT.md``
"""

from __future__ import annotations

import json
import platform
import sys
import time
from pathlib import Path

from gcs_tools import report

COLUMNS = [  # (key, header)
    ("hb_gap_max_s", "heartbeat gap max [s]"),
    ("hold_err_max_m", "hold error max [m]"),
    ("sim_rate", "sim s / wall s during"),
    ("sim_rate_before", "before"),
    ("to_stranger", "datagrams to the stranger"),
    ("rss_growth_mb_sim", "RSS growth sim [MB]"),
    ("rss_growth_mb_autopilot", "RSS growth autopilot [MB]"),
    ("tlog_growth_kb", "tlog growth [KB]"),
    ("tlog_records_lost", "tlog records lost"),
]
SKIP = {"must_hold", "full", "result"}


def fmt(v) -> str:
    return report.fmt(v, digits=3)


def render(cases: dict) -> str:
    known = {k for k, _ in COLUMNS}
    lines = [
        "# Reliability: the fault campaign",
        "",
        "The campaign (`tests/faults/`) attacks the real `sitl-sim` and `sitl-autopilot` processes on",
        "loopback while the vehicle hovers at 3 m, and checks what must hold in each case. `make test`",
        "runs every case at a reduced size; `make faults` runs them at full size and writes this page.",
        "Figures: the longest gap between the autopilot's heartbeats at the genuine ground station",
        "(kernel receive times), the largest distance from the hover point, simulated seconds per wall",
        "second during the attack (lockstep at `--speed max`; the attacker shares the 2 CPUs), datagrams",
        "the attacker got back, memory and tlog growth, and tlog records pymavlink cannot read.",
        "",
        f"Run: {time.strftime('%Y-%m-%d')}, {platform.machine()}, Python {platform.python_version()}, "
        f"{'full size' if all(c.get('full') for c in cases.values()) else 'reduced size (make test)'}.",
        "",
        "| case | what must hold | result | " + " | ".join(h for _, h in COLUMNS) + " | other |",
        "|---|---|---|" + "---|" * (len(COLUMNS) + 1),
    ]
    for name in sorted(cases):
        c = cases[name]
        other = ", ".join(f"{k} {fmt(v)}" for k, v in sorted(c.items()) if k not in known | SKIP)
        cells = [name, c.get("must_hold", ""), c.get("result", "?")] + [fmt(c.get(k)) for k, _ in COLUMNS] + [other]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines + reading(cases)) + "\n"


def reading(cases: dict) -> list[str]:
    """What the table says, computed from it (so that it cannot go stale)."""
    shares = {
        n: c["sim_rate"] / c["sim_rate_before"]
        for n, c in cases.items()
        if c.get("sim_rate") is not None and c.get("sim_rate_before")
    }
    out = ["", "## Reading it", ""]
    if shares:
        worst = min(shares, key=shares.get)
        out.append(
            f"- Floods and fuzz slow lockstep down but never stop it: the worst case, {worst}, kept "
            f"{100 * shares[worst]:.0f} % of the rate measured just before it (the campaign requires >= 5 %); "
            "the heartbeat has a wall-clock floor of one per second besides."
        )
    restarts = [c["hb_gap_max_s"] for n, c in cases.items() if n.startswith("SIGKILL") and "hb_gap_max_s" in c]
    if restarts:
        out.append(
            f"- SIGKILL and restart: heartbeat gaps of {min(restarts):.2g}-{max(restarts):.2g} s; where the autopilot "
            "was killed the gap is the time it was down (killed, restarted, started up), where only the simulator "
            "was, the autopilot's wall-clock floor of one heartbeat per second. The vehicle ends disarmed on the "
            "ground, as a restart must leave it (a restarted simulator starts landed, a restarted autopilot disarmed)."
        )
    if "fuzz gcs-open" in cases:
        out.append(
            "- `fuzz gcs-open` (no signing key): mutated genuine commands are valid commands, so the vehicle "
            f"moved up to {fmt(cases['fuzz gcs-open'].get('hold_err_max_m'))} m from its hover point; what must hold "
            "there is only that both processes stay up and answering. Only signing keeps strangers from commanding "
            "(`fuzz gcs-signed`: nothing changed)."
        )
    out.append(
        "- `other`: case-specific figures under their code names (e.g. `recovery_s`: wall time from the "
        "restart to the next lockstep exchange)."
    )
    return out


def main(argv: list[str]) -> int:
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    cases = json.loads(Path(argv[1]).read_text())
    Path(argv[2]).write_text(render(cases))
    print(f"{argv[2]}: {len(cases)} cases")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
