"""Example third-party task plugin for curriculum-rl (installed on its own, found by its
entry point)."""
