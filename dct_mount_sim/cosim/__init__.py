"""Co-simulation: units (subsystems wrapped for communication-step exchange) and runners."""
