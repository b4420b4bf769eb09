"""The live view's side of MAVLink: one thread per ground-station link, which alone reads that
link (its handler feeds :class:`gcs_tools.view.state.ViewState`) and runs the buttons' commands
queued for it, so a command's wait for its COMMAND_ACK keeps the telemetry flowing."""

from __future__ import annotations

import concurrent.futures
import queue
import threading
import time

from gcs_tools.commands._actions import REASON_WAIT_S, reasons, result_line
from gcs_tools.link import LinkError, mavlink2
from gcs_tools.view.actions import ACTIONS, Request
from gcs_tools.view.state import ViewState

PUMP_S = 0.02  # one receive slice [s wall] between looks at the command queue
COMMAND_TIMEOUT_S = 10.0  # a button's answer: the command's own retries take at most ~2.5 s


class LinkWorker:
    """Reads ``link`` into ``state`` (only the vehicle the link talks to) and runs its commands."""

    def __init__(self, link, state: ViewState, wall=time.time):
        self.link = link
        self.system_id = link.system_id
        self.state = state
        self._wall = wall
        self._systems = frozenset({self.system_id})
        self._queue: queue.Queue = queue.Queue()
        self._stop = threading.Event()
        self.errors = 0
        state.vehicle(self.system_id)  # shown (waiting for telemetry) from the start
        link.handlers.append(self._note)
        self._thread = threading.Thread(target=self._run, name=f"view-link-{self.system_id}", daemon=True)

    def _note(self, msg) -> None:
        self.state.note(msg, self._wall(), self._systems)

    def start(self) -> LinkWorker:
        self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self.link.pump(PUMP_S)
            except Exception:  # never let one bad moment end the view's telemetry
                self.errors += 1
                time.sleep(PUMP_S)
            while True:
                try:
                    req, fut = self._queue.get_nowait()
                except queue.Empty:
                    break
                if fut.set_running_or_notify_cancel():
                    try:
                        fut.set_result(self._execute(req))
                    except Exception as exc:
                        fut.set_exception(exc)

    def _execute(self, req: Request) -> dict:
        link = self.link
        said: list[str] = []
        since = len(link.statustexts)
        try:
            label, result = ACTIONS[req.command](link, req, said.append)
        except LinkError as exc:
            return {"ok": False, "result": None, "line": f"{req.command}: {exc}"}
        link.pump(REASON_WAIT_S)
        return {
            "ok": result == mavlink2.MAV_RESULT_ACCEPTED,
            "result": int(result),
            "line": result_line(label, result, reasons(link, since)),
        }

    def submit(self, req: Request, timeout_s: float = COMMAND_TIMEOUT_S) -> dict:
        """Run ``req`` on this link's thread; its answer (``ok``, ``result``, ``line``)."""
        fut: concurrent.futures.Future = concurrent.futures.Future()
        self._queue.put((req, fut))
        try:
            return fut.result(timeout_s)
        except concurrent.futures.TimeoutError:
            fut.cancel()
            return {"ok": False, "result": None, "line": f"{req.command}: no answer within {timeout_s:g} s"}

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(2.0)
        self.link.close()


__all__ = ["LinkWorker"]
