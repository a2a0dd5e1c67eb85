"""pytest plugin for golden-trace checks (being written; see lqpscen.trace.golden)."""
