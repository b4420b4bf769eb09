"""Integration tests: the real sitl-sim and sitl-autopilot processes over loopback UDP."""
