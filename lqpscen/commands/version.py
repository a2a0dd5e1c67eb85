"""``lqpscen version``: print the versions of lqpscen and its numerical stack."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from lqpscen.commands.app import app


@app.command("version")
def version_command() -> int:
    """Print the versions of lqpscen, pin, piqp, dartpy and rerun-sdk."""
    for dist in ("lqpscen", "pin", "piqp", "dartpy", "rerun-sdk", "pydantic"):
        try:
            print(f"{dist} {version(dist)}")
        except PackageNotFoundError:
            print(f"{dist} (not installed)")
    return 0
