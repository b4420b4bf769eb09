"""Real-client tests: MAVSDK-Python (mavsdk-grpc) and MAVProxy against the real processes."""
