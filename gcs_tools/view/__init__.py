"""The live view in a browser (``sitl-gcs view``) and the self-contained comparison of runs
(``sitl-gcs compare``), with no network beyond this machine: the page's scripts and style are
files of this package (``static/``), written here (plain JS and canvas, no third-party library).

- :mod:`gcs_tools.view.state`: what the page shows, built from MAVLink telemetry (pure);
- :mod:`gcs_tools.view.links`: one thread per ground-station link, reading it and running the
  buttons' commands;
- :mod:`gcs_tools.view.actions`: the buttons, checked requests onto ``sitl-gcs`` commands;
- :mod:`gcs_tools.view.server`: the HTTP server (page, Server-Sent Events, token-checked POST).
"""
