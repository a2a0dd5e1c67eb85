"""Scenario + robot → controller program (levels, tasks, constraints, schedules, events)."""
