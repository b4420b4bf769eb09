"""End-to-end tests: sitl-sim + sitl-autopilot as real child processes, driven over MAVLink."""
