"""lqpscen: scenario language and tool for whole-body LQP control of humanoid robots."""

__version__ = "0.1.0"
