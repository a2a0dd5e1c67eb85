"""The control loop (the one place where time advances) and whole runs."""
