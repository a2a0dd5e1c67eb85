"""One module per CLI command; each imports :data:`lqpscen.commands.app.app`
and registers on it.

A command function returns its exit code (an ``int``); the library's exceptions
propagate to :func:`lqpscen.cli.main`, which maps them to exit codes.
"""
