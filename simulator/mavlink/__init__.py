"""The simulator's MAVLink 2 side, split as the autopilot's (``autopilot.mavlink``):

- :mod:`.transport`: the one UDP socket, the parser / encoder (one sequence counter), signing;
- :mod:`.peers`: who the HIL peer is (pinning, silence switch, reclaim) and the client table;
- :mod:`.params_protocol`: PARAM_REQUEST_LIST / READ / SET on the SIM_* table;
- :mod:`.commands`: COMMAND_LONG / COMMAND_INT (pause, schedule, failure injection);
- :mod:`.ports`: what these need from the session and from the link (``typing.Protocol``);
- :mod:`.link`: :class:`~simulator.mavlink.link.SimLink`, which holds the session once, sends
  the HIL exchange, truth, battery and heartbeats, and routes what arrives (the budgeted receive).

The behaviour over the network is described in :mod:`simulator.mavlink.link`.
"""
